"""Extrude layers: GeoJSON (multi)polygons, projected to metres, joined to CSV fields, as prisms."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely
from shapely.errors import GEOSException
from shapely.geometry import shape

from mfpipe.errors import SceneError, about_field
from mfpipe.schemas.layers import CsvJoin, ExtrudeLayer
from mfpipe.sources.geo import transverse_mercator
from mfpipe.sources.mapping import colors, heights
from mfpipe.sources.notes import note
from mfpipe.sources.prisms import prism_triangles
from mfpipe.sources.tabular import from_records, read_csv
from mfpipe.sources.triangles import Triangles

POLYGONAL = ("Polygon", "MultiPolygon")


def _features(path: Path) -> list[dict]:
    """The features of a FeatureCollection, a single Feature, or a bare geometry."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise SceneError(f"{path}: cannot be read as GeoJSON ({exc})", ("path",)) from exc
    kind = data.get("type") if isinstance(data, dict) else None
    if kind == "FeatureCollection" and isinstance(data.get("features"), list):
        return data["features"]
    if kind == "Feature":
        return [data]
    if kind in (*POLYGONAL, "GeometryCollection"):
        return [{"type": "Feature", "geometry": data, "properties": {}}]
    raise SceneError(
        f"{path}: not GeoJSON (expected a FeatureCollection, Feature or geometry)", ("path",)
    )


def _collection(collection: shapely.GeometryCollection) -> tuple[shapely.Geometry, bool]:
    """A GeometryCollection's polygonal members as one (multi)polygon, and whether any member
    was invalid. Invalid members (bow-ties, ...) are repaired with make_valid first, as
    union_all of an invalid polygon fails with a GEOS TopologyException."""
    members = np.array([g for g in collection.geoms if g.geom_type in POLYGONAL], dtype=object)
    invalid = ~shapely.is_valid(members) if len(members) else np.zeros(0, bool)
    if invalid.any():
        fixed = shapely.make_valid(members[invalid], method="structure", keep_collapsed=False)
        parts = shapely.get_parts(fixed)
        members = np.concatenate(
            [members[~invalid], parts[np.isin(shapely.get_type_id(parts), [3, 6])]]
        )
    return shapely.union_all(members), bool(invalid.any())


def _polygons(path: Path, features: list[dict]) -> tuple[list, list[dict], list[int]]:
    """Shapely polygons, property records and 1-based numbers of the features with an area.

    A feature whose properties are neither an object nor null (RFC 7946, 3.2) is a SceneError;
    a GeometryCollection counts by its polygonal members, invalid ones repaired (noted)."""
    geometries, records, numbers, skipped, repaired = [], [], [], 0, 0
    for number, feature in enumerate(features, start=1):
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        try:
            polygon = shape(geometry)
        except Exception:  # shapely raises many kinds for malformed coordinates
            polygon = None
        if polygon is not None and polygon.geom_type == "GeometryCollection":
            try:
                polygon, invalid = _collection(polygon)
            except GEOSException:  # beyond make_valid's repair: not drawn
                polygon, invalid = None, False
            repaired += invalid
        if polygon is None or polygon.geom_type not in POLYGONAL or polygon.is_empty:
            skipped += 1
            continue
        properties = feature.get("properties")
        if properties is not None and not isinstance(properties, dict):
            raise SceneError(
                f"{path}: feature {number} has properties of type {type(properties).__name__} "
                f"({json.dumps(properties)[:40]}); GeoJSON properties are an object or null",
                ("path",),
            )
        geometries.append(polygon)
        record = dict(properties or {})
        if "id" in feature:  # GeoJSON's feature id is a field too, unless a property has the name
            record.setdefault("id", feature["id"])
        records.append(record)
        numbers.append(number)
    if repaired:
        note(
            f"{path}: repaired the invalid polygons of {repaired} geometry collections with "
            "shapely.make_valid before joining their members"
        )
    if skipped:
        note(f"{path}: skipped {skipped} features without a readable polygon")
    if not geometries:
        raise SceneError(f"{path}: no feature has a polygon or multipolygon", ("path",))
    return geometries, records, numbers


def _project(path: Path, geometries: np.ndarray, projection: str) -> np.ndarray:
    """The geometries in metres (or untouched for projection none); coordinates must be finite.

    Positions [x, y, z] (RFC 7946 allows an elevation) are used as [x, y]: z is dropped, for
    either projection (a prism's elevations are its layer's base and height)."""
    geometries = shapely.force_2d(geometries)
    coords = shapely.get_coordinates(geometries)
    if not np.isfinite(coords).all():
        raise SceneError(f"{path}: coordinates contain NaN or infinity", ("path",))
    if projection == "none":
        return geometries
    if (np.abs(coords[:, 0]) > 180.0).any() or (np.abs(coords[:, 1]) > 90.0).any():
        raise SceneError(
            f"{path}: coordinates are not longitude/latitude degrees (x spans "
            f"{coords[:, 0].min():.6g}..{coords[:, 0].max():.6g}); if they are metres already, "
            "set projection: none",
            ("projection",),
        )
    centre = (coords.min(axis=0) + coords.max(axis=0)) / 2
    return shapely.transform(geometries, lambda xy: transverse_mercator(xy, centre))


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


def _join(join: CsvJoin, records: list[dict], source: str) -> list[dict]:
    """Records with the CSV's columns added where the feature's key matches a row's."""
    with about_field("join", "path"):
        table = read_csv(join.path)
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


def extrude_layer(layer: ExtrudeLayer) -> Triangles:
    """The triangles of an `extrude` layer: one prism per feature."""
    source = str(layer.path)
    geometries, records, numbers = _polygons(layer.path, _features(layer.path))
    projected = _project(layer.path, np.array(geometries), layer.projection)
    geometries = _repaired(layer.path, projected, numbers)
    if layer.join is not None:
        records = _join(layer.join, records, source)
    table = from_records(source, records, lambda i: f"feature {numbers[i]}")
    with about_field("height", "field"):
        height = heights(layer.height, table)
    with about_field("color", "field"):
        colour = colors(layer.color, table)
    return prism_triangles(geometries, np.full(len(height), layer.base), height, colour)
