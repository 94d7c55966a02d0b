"""Voronoi layers: points with fields -> clipped Voronoi cells (scipy / Qhull) -> prisms."""

from __future__ import annotations

import numpy as np
import shapely
from scipy.spatial import QhullError, Voronoi

from mfpipe.errors import SceneError, about_field
from mfpipe.schemas.layers import CsvPoints, PointSource, VoronoiLayer
from mfpipe.sources.mapping import colors, heights
from mfpipe.sources.notes import note
from mfpipe.sources.prisms import prism_triangles
from mfpipe.sources.tabular import Table, read_csv
from mfpipe.sources.triangles import Triangles

MAX_COORDINATE = 1e80
"""Largest |x| or |y| of a point. Qhull runs scaled, but the clipping (GEOS) squares
coordinates in its predicates and areas: it loses cells from about 1e102, fails with topology
errors a little above and overflows float64 near 1e154. (No renderer draws such a scene anyway:
geometry is float32, below 3.4e38.)"""


def _points(source: PointSource) -> tuple[np.ndarray, Table]:
    """(N, 2) float64 points and their table; missing or repeated points are errors."""
    if isinstance(source, CsvPoints):
        with about_field("points", "path"):
            table = read_csv(source.path)
        with about_field("points", "x"):
            xs = table.numbers(source.x)
        with about_field("points", "y"):
            ys = table.numbers(source.y)
        xy = np.column_stack([xs, ys])
    else:
        columns = {"x": list(source.x), "y": list(source.y)} | source.fields
        table = Table("inline points", columns, len(source.x), lambda i: f"point {i + 1}")
        xy = np.column_stack([source.x, source.y]).astype(np.float64)
    if len(xy) == 0:
        raise SceneError(f"{table.source}: there are no points", ("points",))
    gaps = np.flatnonzero(np.isnan(xy).any(axis=1))
    if len(gaps):
        raise SceneError(
            f"{table.source}: {table.row_name(int(gaps[0]))} has no x or y coordinate", ("points",)
        )
    names = (source.x, source.y) if isinstance(source, CsvPoints) else ("x", "y")
    for k, name in enumerate(names):
        huge = np.flatnonzero(np.abs(xy[:, k]) > MAX_COORDINATE)
        if len(huge):
            raise SceneError(
                f"{table.source}: column {name!r} of {table.row_name(int(huge[0]))} is "
                f"{xy[huge[0], k]:g}, beyond the ±{MAX_COORDINATE:g} a Voronoi diagram can "
                "handle in float64",
                ("points", "x" if k == 0 else "y"),
            )
    _, first, inverse = np.unique(xy, axis=0, return_index=True, return_inverse=True)
    repeated = np.flatnonzero(first[inverse.ravel()] != np.arange(len(xy)))
    if len(repeated):
        k = int(repeated[0])
        raise SceneError(
            f"{table.source}: {table.row_name(k)} repeats the point of "
            f"{table.row_name(int(first[inverse.ravel()[k]]))}; a Voronoi cell "
            "needs distinct points",
            ("points",),
        )
    return xy, table


def _boundary(layer: VoronoiLayer, xy: np.ndarray) -> shapely.Geometry:
    """The clip region: the given polygon (repaired if invalid), or the grown bounding box."""
    if layer.boundary is not None:
        polygon = shapely.Polygon(layer.boundary)
        if not polygon.is_valid:
            polygon = shapely.make_valid(polygon, method="structure", keep_collapsed=False)
            note("voronoi boundary: the polygon was invalid and was repaired with make_valid")
        if polygon.area <= 0.0:
            raise SceneError("voronoi boundary: the polygon has no area", ("boundary",))
        return polygon
    low, high = xy.min(axis=0), xy.max(axis=0)
    grow = layer.margin * max(float((high - low).max()), 1.0 if len(xy) == 1 else 0.0)
    return shapely.box(*(low - grow), *(high + grow))


def _cells(xy: np.ndarray, boundary: shapely.Geometry) -> np.ndarray:
    """(N,) Voronoi cells as polygons: Qhull with four far points so every cell is bounded.

    Qhull runs on centred coordinates scaled to the far points' reach (about ±1), so its
    tolerances do not depend on the scene's units; an extent beyond 4 * MAX_COORDINATE (a huge
    boundary or margin) and Qhull's own failures are SceneErrors."""
    low, high = np.array(shapely.bounds(boundary)).reshape(2, 2)
    low, high = np.minimum(low, xy.min(axis=0)), np.maximum(high, xy.max(axis=0))
    with np.errstate(over="ignore", invalid="ignore"):
        centre, reach = (low + high) / 2, 10.0 * max(float((high - low).max()), 1.0)
        extent = max(float(np.abs([low, high]).max()), reach / 10.0)
    if not extent <= 4.0 * MAX_COORDINATE:  # also NaN
        raise SceneError(
            f"voronoi: the points and boundary (with its margin) span [{low[0]:g}, {high[0]:g}] "
            f"x [{low[1]:g}, {high[1]:g}], beyond the ±{4.0 * MAX_COORDINATE:g} a Voronoi "
            "diagram can handle in float64"
        )
    far = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    try:
        diagram = Voronoi(np.vstack([(xy - centre) / reach, far]))
    except (QhullError, ValueError) as exc:
        reason = str(exc).strip().splitlines()[0]
        raise SceneError(
            f"voronoi: Qhull could not compute the cells of {len(xy)} points (nearly "
            f"coincident or collinear for their extent?): {reason}",
            ("points",),
        ) from exc
    regions = [diagram.regions[r] for r in diagram.point_region[: len(xy)]]
    counts = np.array([len(r) for r in regions])
    owner = np.repeat(np.arange(len(xy)), counts)
    corners = diagram.vertices[np.concatenate(regions)] * reach + centre
    middle = np.column_stack([np.bincount(owner, corners[:, k]) for k in (0, 1)]) / counts[:, None]
    offset = corners - middle[owner]
    angle = np.arctan2(offset[:, 1], offset[:, 0])
    order = np.lexsort((angle, owner))  # each cell's corners counter-clockwise
    rings = shapely.linearrings(corners[order], indices=owner[order])
    return shapely.polygons(rings)


def voronoi_layer(layer: VoronoiLayer) -> Triangles:
    """The triangles of a `voronoi` layer: a prism per point's cell inside the boundary."""
    xy, table = _points(layer.points)
    boundary = _boundary(layer, xy)
    cells = shapely.intersection(_cells(xy, boundary), boundary)
    if layer.gap > 0.0:
        cells = shapely.buffer(cells, -layer.gap / 2, join_style="mitre")
    empty = int((shapely.area(cells) <= 0.0).sum())
    if empty:
        note(
            f"{table.source}: {empty} of {len(xy)} points have no cell (outside the boundary, "
            "or narrower than the gap)"
        )
    with about_field("height", "field"):
        height = heights(layer.height, table)
    with about_field("color", "field"):
        colour = colors(layer.color, table)
    return prism_triangles(cells, np.full(len(xy), layer.base), height, colour)
