"""A known lon/lat point lands at its known projected metres, truths that owe nothing to mfpipe.

Web Mercator (EPSG:3857) has a closed form on its sphere of radius a = 6378137 m:
x = a lon, y = a ln tan(pi/4 + lat/2) (radians). UTM zone 18N (EPSG:32618) puts its central
meridian, 75 W, at the false easting of exactly 500 000 m, and a point on it at the meridian's
arc length from the equator times the scale factor 0.9996: at 45 N on WGS 84 that is
4 984 944.378 m * 0.9996 = 4 982 950.400 m. A small square with its south-west corner at the
point is extruded with the projection named; that corner is the lowest x and y of its prisms.
"""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely
from pydantic import TypeAdapter
from pyproj import Transformer

from mfpipe.sources import DataWarning, build_layers
from mfpipe_schemas.layers import Layer

WEB_MERCATOR_RADIUS = 6378137.0
EIFFEL = (2.2945, 48.8584)
UTM_POINT = (-75.0, 45.0)
UTM_TRUTH = (500000.0, 4982950.400)
"""Published: the false easting, and 0.9996 times the WGS 84 meridian arc to 45 N."""
SIDE = 0.001
"""Degrees: the square's side."""


def web_mercator(lon: float, lat: float) -> tuple[float, float]:
    """The closed form of EPSG:3857 (spherical Mercator on the WGS 84 semi-major axis)."""
    lam, phi = math.radians(lon), math.radians(lat)
    return WEB_MERCATOR_RADIUS * lam, WEB_MERCATOR_RADIUS * math.log(
        math.tan(math.pi / 4 + phi / 2)
    )


def lowest_corner(tmp_path: Path, corner: tuple[float, float], projection: str) -> np.ndarray:
    """The smallest x and y of the extruded square whose south-west corner is at corner."""
    lon, lat = corner
    square = shapely.box(lon, lat, lon + SIDE, lat + SIDE)
    feature = {"type": "Feature", "geometry": json.loads(shapely.to_geojson(square))}
    path = tmp_path / "square.geojson"
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feature]}))
    layer = TypeAdapter(Layer).validate_python(
        {"type": "extrude", "path": str(path), "projection": projection}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # Web Mercator's distortion note
        triangles = build_layers([layer])[0]
    return triangles.positions.reshape(-1, 3).min(axis=0)[:2]


def test_the_closed_forms_are_what_pyproj_computes() -> None:
    """The truths themselves: the Mercator closed form and the published UTM northing agree
    with pyproj to a millimetre (so the test's truths are right, not just self-consistent)."""
    mercator = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True)
    utm = Transformer.from_crs("EPSG:4326", "EPSG:32618", always_xy=True)
    assert mercator.transform(*EIFFEL) == pytest.approx(web_mercator(*EIFFEL), abs=1e-3)
    assert utm.transform(*UTM_POINT) == pytest.approx(UTM_TRUTH, abs=1e-3)


@pytest.mark.parametrize(
    ("projection", "corner", "truth"),
    [
        ("EPSG:3857", EIFFEL, web_mercator(*EIFFEL)),
        ("EPSG:32618", UTM_POINT, UTM_TRUTH),
    ],
)
def test_a_lonlat_point_lands_at_its_projected_metres(
    tmp_path: Path, projection: str, corner: tuple[float, float], truth: tuple[float, float]
) -> None:
    """The square's corner is at the truth's metres (x east, y north) to a millimetre."""
    assert lowest_corner(tmp_path, corner, projection) == pytest.approx(truth, abs=1e-3)
