"""Treemap layers: leaves as boxes on thin plinths, one plinth per group and nesting level."""

from __future__ import annotations

import numpy as np

from mfpipe.errors import SceneError, about_field
from mfpipe.schemas.layers import TreemapLayer
from mfpipe.sources.auto_height import resolved_height
from mfpipe.sources.boxes import box_triangles
from mfpipe.sources.hierarchy import read_tree
from mfpipe.sources.layout import layout_tree, summed
from mfpipe.sources.mapping import colors, heights
from mfpipe.sources.notes import note
from mfpipe.sources.tabular import Table
from mfpipe.sources.triangles import Triangles
from mfpipe.srgb import srgb_to_linear


def _leaf_areas(layer: TreemapLayer, table: Table) -> np.ndarray:
    """(L,) relative leaf areas; missing ones are 0 (not drawn, noted), negative ones an error.

    Areas are relative, so they are divided by the largest: sums over groups then stay finite
    however large the field's values (two leaves of 1e308 would overflow float64)."""
    if layer.area is None:
        return np.ones(table.rows)
    with about_field("area"):
        areas = table.numbers(layer.area)  # finite or NaN: infinite cells are SceneErrors
    negative = np.flatnonzero(areas < 0.0)
    if len(negative):
        where = table.row_name(int(negative[0]))
        raise SceneError(
            f"{table.source}: area field {layer.area!r} is negative at {where}", ("area",)
        )
    areas = np.nan_to_num(areas, nan=0.0)
    largest = float(areas.max()) if len(areas) else 0.0
    return areas / largest if largest > 0.0 else areas


def _tree_depths(parent: np.ndarray) -> np.ndarray:
    """(M,) nesting depth of every node (the root 0); parents precede their children."""
    depth = np.zeros(len(parent), np.int64)
    for node in range(1, len(parent)):
        depth[node] = depth[parent[node]] + 1
    return depth


def treemap_layer(layer: TreemapLayer) -> Triangles:
    """The triangles of a `treemap` layer: a box per leaf with space, a plinth per group."""
    used = [
        (layer.area, ("area",)),
        (getattr(layer.height, "field", None), ("height", "field")),
        (getattr(layer.color, "field", None), ("color", "field")),
    ]
    fields = {name: field for name, field in reversed(used) if isinstance(name, str)}
    with about_field("source"):
        tree = read_tree(layer.source, fields)
    table = tree.table
    areas = _leaf_areas(layer, table)
    if not (areas > 0.0).any():
        raise SceneError(
            f"{table.source}: every leaf has zero or missing area {layer.area!r}", ("area",)
        )
    x, y = layer.origin
    rect = np.array([x, y, x + layer.size[0], y + layer.size[1]])
    rects, depth = layout_tree(tree, summed(tree, areas), rect, layer.layout, layer.padding)
    footprint = rects[:, 2:] - rects[:, :2]
    drawn = ~np.isnan(rects[:, 0]) & (footprint > 0.0).all(axis=1)
    leaf_drawn = drawn[tree.leaves]
    missing = int((areas <= 0.0).sum())  # zero, missing, or too small beside the largest
    if missing:
        note(
            f"{table.source}: {missing} of {len(areas)} leaves have zero or missing area "
            f"{layer.area!r} and are not drawn"
        )
    squeezed = np.flatnonzero(~leaf_drawn & (areas > 0.0))
    if len(squeezed):
        # An area but no cell: the padding takes up to half of a small cell at every level, so
        # deep nesting (or an area tiny beside the others) shrinks the cell to nothing.
        deepest = int(_tree_depths(tree.parent)[tree.leaves[squeezed]].max())
        why = (
            f"{len(squeezed)} of {len(areas)} leaves have an area but their cells shrink to "
            f"nothing (nested up to {deepest} levels deep with padding {layer.padding:g}, or "
            "tiny beside the largest area); lower the padding or flatten the hierarchy"
        )
        if not leaf_drawn.any():
            raise SceneError(f"{table.source}: no leaf can be drawn: {why}", ("padding",))
        note(f"{table.source}: {why}; they are not drawn")
    is_group = np.ones(len(tree.parent), bool)
    is_group[tree.leaves] = False
    groups = np.flatnonzero(is_group & drawn) if layer.level_height > 0.0 else np.empty(0, int)
    leaves = tree.leaves[leaf_drawn]
    leaf_z = (depth[leaves] * layer.level_height)[:, None]
    group_z = (depth[groups] * layer.level_height)[:, None]
    with about_field("height", "field"):
        placed = np.concatenate([leaves, groups])
        corners = np.vstack([rects[placed, :2], rects[placed, 2:]])
        spec = resolved_height(layer.height, corners, table.source)
        leaf_h = heights(spec, table)[leaf_drawn][:, None]
    origin = np.vstack([
        np.hstack([rects[leaves, :2], leaf_z]),
        np.hstack([rects[groups, :2], group_z]),
    ])  # fmt: skip
    extent = np.vstack([
        np.hstack([footprint[leaves], leaf_h]),
        np.hstack([footprint[groups], np.full((len(groups), 1), layer.level_height)]),
    ])  # fmt: skip
    plinth = np.tile(srgb_to_linear(layer.plinth_color), (len(groups), 1))
    with about_field("color", "field"):
        leaf_colors = colors(layer.color, table)[leaf_drawn]
    box_colors = np.vstack([leaf_colors, plinth])
    return box_triangles(origin, extent, box_colors)
