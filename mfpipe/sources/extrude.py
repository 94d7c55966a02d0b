"""Extrude layers: vector-file (multi)polygons, projected to metres, joined to table fields, as
prisms."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from pyproj import CRS

from mfpipe.errors import SceneError, about_field
from mfpipe.schemas.layers import ExtrudeLayer, TableJoin
from mfpipe.sources.auto_height import resolved_height
from mfpipe.sources.geo import transverse_mercator
from mfpipe.sources.mapping import colors, heights
from mfpipe.sources.notes import note
from mfpipe.sources.prisms import prism_triangles
from mfpipe.sources.projection import LONLAT, Request, project, to_lonlat
from mfpipe.sources.tabular import from_records, read_table
from mfpipe.sources.triangles import Triangles
from mfpipe.sources.vector import Polygons, read_polygons


@dataclass(frozen=True)
class Extrusion:
    """An extrude layer's features as read, before projection."""

    polygons: Polygons
    request: Request
    """What the layer asks of the scene's projection."""


def _source_crs(polygons: Polygons) -> CRS:
    """The features' CRS: the file's, or lon/lat where it names none."""
    return polygons.crs if polygons.crs is not None else LONLAT


def _degrees(path: Path, coords: np.ndarray) -> None:
    """Require longitude/latitude degrees (|x| <= 180, |y| <= 90)."""
    if (np.abs(coords[:, 0]) > 180.0).any() or (np.abs(coords[:, 1]) > 90.0).any():
        raise SceneError(
            f"{path}: coordinates are not longitude/latitude degrees (x spans "
            f"{coords[:, 0].min():.6g}..{coords[:, 0].max():.6g}); if they are metres already, "
            "set projection: none",
            ("projection",),
        )


def _project(layer: ExtrudeLayer, polygons: Polygons, target: CRS | None) -> np.ndarray:
    """The geometries in metres (or untouched for projection none); coordinates must be finite.

    Positions [x, y, z] (RFC 7946 allows an elevation) are used as [x, y]: z is dropped, for
    every projection (a prism's elevations are its layer's base and height)."""
    path = layer.path
    geometries = shapely.force_2d(polygons.geometries)
    coords = shapely.get_coordinates(geometries)
    if not np.isfinite(coords).all():
        raise SceneError(f"{path}: coordinates contain NaN or infinity", ("path",))
    if layer.projection == "none":
        return geometries
    source_crs = _source_crs(polygons)
    if source_crs.is_geographic:
        _degrees(path, coords)
    if layer.projection == "transverse_mercator":
        if not source_crs.is_geographic:
            raise SceneError(
                f"{path}: transverse_mercator takes lon/lat, this file is in "
                f"{source_crs.to_string()}; use projection auto or none",
                ("projection",),
            )
        centre = (coords.min(axis=0) + coords.max(axis=0)) / 2
        return shapely.transform(geometries, lambda xy: transverse_mercator(xy, centre))
    assert target is not None  # an auto or explicit layer always has a scene CRS
    return project(geometries, source_crs, target, str(path))


def _repaired(path: Path, geometries: np.ndarray, numbers: list[int]) -> np.ndarray:
    """Invalid polygons repaired with make_valid ('structure': shells bound, holes cut)."""
    invalid = np.flatnonzero(~shapely.is_valid(geometries))
    if len(invalid) == 0:
        return geometries
    fixed = shapely.make_valid(geometries[invalid], method="structure", keep_collapsed=False)
    parts, owner = shapely.get_parts(fixed, return_index=True)
    polygonal = np.isin(shapely.get_type_id(parts), [3, 6])  # Polygon, MultiPolygon
    out = geometries.copy()
    for k, index in enumerate(invalid):
        out[index] = shapely.union_all(parts[polygonal & (owner == k)])
    listed = ", ".join(str(numbers[i]) for i in invalid[:5]) + (", ..." if len(invalid) > 5 else "")
    lost = int(shapely.is_empty(out[invalid]).sum())
    lost_text = f"; {lost} had no area left and are not drawn" if lost else ""
    note(
        f"{path}: repaired {len(invalid)} invalid polygons with shapely.make_valid "
        f"(features {listed}){lost_text}"
    )
    return out


def _join(join: TableJoin, records: list[dict], source: str) -> list[dict]:
    """Records with the table's columns added where the feature's key matches a row's."""
    with about_field("join", "path"):
        table = read_table(join.path)
    key = join.property or join.column
    with about_field("join", "column"):
        keys = [str(k).strip() for k in table.column(join.column)]
    rows: dict[str, int] = {}
    for i, value in enumerate(keys):
        if value in rows:
            raise SceneError(
                f"{join.path}: key {value!r} of column {join.column!r} appears "
                f"twice ({table.row_name(rows[value])} and {table.row_name(i)})",
                ("join", "column"),
            )
        rows[value] = i
    if not any(key in record for record in records):
        fields = ", ".join(sorted({k for r in records for k in r})) or "none"
        raise SceneError(
            f"{source}: no feature property {key!r} to join on; the properties are: {fields}",
            ("join", "property" if join.property else "column"),
        )
    matched = [rows.get(str(record.get(key, "")).strip()) for record in records]
    unmatched = [str(r.get(key)) for r, m in zip(records, matched, strict=True) if m is None]
    if unmatched:
        shown = ", ".join(map(repr, unmatched[:3])) + (", ..." if len(unmatched) > 3 else "")
        note(
            f"{source}: {len(unmatched)} of {len(records)} features have no row in {join.path} "
            f"({key} {shown})"
        )
    unused = sorted(set(rows) - {keys[m] for m in matched if m is not None})
    if unused:
        shown = ", ".join(map(repr, unused[:3])) + (", ..." if len(unused) > 3 else "")
        note(
            f"{join.path}: {len(unused)} rows match no feature of {source} ({join.column} {shown})"
        )
    blank = dict.fromkeys(table.columns)
    return [
        record
        | ({name: cells[m] for name, cells in table.columns.items()} if m is not None else blank)
        for record, m in zip(records, matched, strict=True)
    ]


def read_extrusion(layer: ExtrudeLayer) -> Extrusion:
    """An extrude layer's features, read from its file."""
    polygons = read_polygons(layer.path, layer.layer)
    crs = _source_crs(polygons)
    lonlat = to_lonlat(polygons.geometries, crs) if layer.projection == "auto" else None
    request = Request(layer.projection, lonlat)
    return Extrusion(polygons, request)


def extrusion_triangles(layer: ExtrudeLayer, extrusion: Extrusion, target: CRS | None) -> Triangles:
    """The triangles of an `extrude` layer: one prism per feature, in the scene's CRS."""
    source = str(layer.path)
    polygons = extrusion.polygons
    geometries = _repaired(layer.path, _project(layer, polygons, target), polygons.numbers)
    records = polygons.records
    if layer.join is not None:
        records = _join(layer.join, records, source)
    table = from_records(source, records, lambda i: f"feature {polygons.numbers[i]}")
    with about_field("height", "field"):
        spec = resolved_height(layer.height, shapely.get_coordinates(geometries), source)
        height = heights(spec, table)
    with about_field("color", "field"):
        colour = colors(layer.color, table)
    return prism_triangles(geometries, np.full(len(height), layer.base), height, colour)
