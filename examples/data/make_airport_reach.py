"""Write airports-pacific-reach.geojson: the ground within REACH of an airport of
airports-pacific.csv, the boundary that clips the `airports` example's Voronoi cells.

The discs are buffered in a Lambert azimuthal equal-area projection centred on the airports
(metres, so the reach is the same on the ground everywhere), united, and written as lon/lat
(RFC 7946): the part across ±180° (west of Adak, 176.6° W) is split there, each piece in
[-180, 180]. Run: python make_airport_reach.py
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import shapely
import shapely.affinity
from pyproj import Transformer

HERE = Path(__file__).parent
REACH = 250_000.0
"""Metres of ground around each airport."""
CENTRE = "+proj=laea +lat_0=28.5 +lon_0=-154.6 +datum=WGS84 +units=m +no_defs"
"""Near the circular mean of the airports' longitudes and the middle of their latitudes."""
DIGITS = 5
"""Decimals of the written degrees (about 1 m)."""


def _airports(path: Path) -> np.ndarray:
    """(N, 2) lon/lat of the airports."""
    with path.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    return np.array([[float(r["longitude"]), float(r["latitude"])] for r in rows])


def _split_at_antimeridian(geometry: shapely.Geometry) -> list[shapely.Polygon]:
    """Polygons with longitudes in [0, 360) cut at 180° and moved into [-180, 180]."""
    east = shapely.clip_by_rect(geometry, 0.0, -90.0, 180.0, 90.0)
    west = shapely.affinity.translate(
        shapely.clip_by_rect(geometry, 180.0, -90.0, 360.0, 90.0), -360.0
    )
    return [p for part in (east, west) for p in shapely.get_parts(part) if p.area > 0.0]


def main(
    source: Path = HERE / "airports-pacific.csv",
    path: Path = HERE / "airports-pacific-reach.geojson",
) -> None:
    """Buffer, unite and write the reach of the airports (default: beside this file)."""
    lonlat = _airports(source)
    forward = Transformer.from_crs("EPSG:4326", CENTRE, always_xy=True)
    back = Transformer.from_crs(CENTRE, "+proj=longlat +datum=WGS84 +lon_wrap=180", always_xy=True)
    xy = np.column_stack(forward.transform(lonlat[:, 0], lonlat[:, 1]))
    reach = shapely.union_all(shapely.buffer(shapely.points(xy), REACH, quad_segs=8))
    wrapped = shapely.transform(reach, lambda c: np.column_stack(back.transform(c[:, 0], c[:, 1])))
    pieces = _split_at_antimeridian(shapely.make_valid(wrapped))
    rounded = shapely.set_precision(shapely.MultiPolygon(pieces), 10.0**-DIGITS)
    feature = {
        "type": "Feature",
        "properties": {"reach_m": REACH},
        "geometry": json.loads(shapely.to_geojson(rounded)),
    }
    text = json.dumps({"type": "FeatureCollection", "features": [feature]}, separators=(",", ":"))
    path.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
