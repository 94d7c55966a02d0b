"""Write us-boundary.geojson: the polygons of the United States of America from Natural Earth's
1:110m countries (naturalearth_lowres.shp), the boundary that clips the `us_airports` example's
Voronoi cells.

A Voronoi boundary file is the union of all its polygons, so the one country is taken out of the
177 and written alone as lon/lat (RFC 7946): the lower 48, Alaska and the Hawaiian islands, ten
polygons, none across ±180°. Run: python make_us_boundary.py
"""

from __future__ import annotations

import json
from pathlib import Path

import pyogrio
import shapely

HERE = Path(__file__).parent
NAME = "United States of America"
"""The country's `name` in Natural Earth."""
DIGITS = 5
"""Decimals of the written degrees (about 1 m)."""


def main(
    source: Path = HERE / "naturalearth_lowres.shp",
    path: Path = HERE / "us-boundary.geojson",
) -> None:
    """Pick the country's multipolygon and write it (default: beside this file)."""
    countries = pyogrio.read_dataframe(source, columns=["name"])
    (geometry,) = countries.geometry[countries["name"] == NAME]
    rounded = shapely.set_precision(geometry, 10.0**-DIGITS)
    feature = {
        "type": "Feature",
        "properties": {"name": NAME},
        "geometry": json.loads(shapely.to_geojson(rounded)),
    }
    text = json.dumps({"type": "FeatureCollection", "features": [feature]}, separators=(",", ":"))
    path.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
