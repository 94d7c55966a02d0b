"""Treemap layouts: nested rectangles whose areas follow the weights (squarified, slice-and-dice).

Rectangles are rows [x0, y0, x1, y1] in world units; NaN rows are nodes that get no space.
"""

from __future__ import annotations

import numpy as np

from mfpipe.sources.hierarchy import Tree


def _worst(largest: float, smallest: float, total: float, side: float) -> float:
    """The worst aspect ratio of a row of cells of the given total area along a side."""
    return max(side * side * largest / (total * total), total * total / (side * side * smallest))


def squarify(areas: np.ndarray, rect: np.ndarray) -> np.ndarray:
    """Cells of areas (sorted descending, summing to the rect's area) by Bruls et al. (2000)."""
    x0, y0, x1, y1 = rect
    out = np.empty((len(areas), 4))
    i = 0
    while i < len(areas):
        width, height = x1 - x0, y1 - y0
        side = min(width, height)
        if side <= 0.0:
            out[i:] = [x0, y0, x0, y0]
            break
        total, j = areas[i], i + 1
        ratio = _worst(areas[i], areas[i], total, side)
        while j < len(areas):
            candidate = _worst(areas[i], areas[j], total + areas[j], side)
            if candidate > ratio:
                break
            total, ratio, j = total + areas[j], candidate, j + 1
        edges = np.concatenate([[0.0], np.cumsum(areas[i:j])]) / total
        if width >= height:  # a column along the left side
            column = min(total / height, width)
            ys = y0 + edges * height
            out[i:j] = np.column_stack(
                [np.full(j - i, x0), ys[:-1], np.full(j - i, x0 + column), ys[1:]]
            )
            x0 += column
        else:  # a row along the bottom
            row = min(total / width, height)
            xs = x0 + edges * width
            out[i:j] = np.column_stack(
                [xs[:-1], np.full(j - i, y0), xs[1:], np.full(j - i, y0 + row)]
            )
            y0 += row
        i = j
    return out


def slice_and_dice(weights: np.ndarray, rect: np.ndarray, along_x: bool) -> np.ndarray:
    """Cells of weights in their order, as strips across x (or y) proportional to the weights."""
    x0, y0, x1, y1 = rect
    edges = np.concatenate([[0.0], np.cumsum(weights)]) / weights.sum()
    count = len(weights)
    if along_x:
        xs = x0 + edges * (x1 - x0)
        return np.column_stack([xs[:-1], np.full(count, y0), xs[1:], np.full(count, y1)])
    ys = y0 + edges * (y1 - y0)
    return np.column_stack([np.full(count, x0), ys[:-1], np.full(count, x1), ys[1:]])


def _inset(rect: np.ndarray, amount: float) -> np.ndarray:
    """The rectangle shrunk by amount on every side, by at most a quarter of its width/depth.

    A cell smaller than the padding thus keeps half its size instead of vanishing.
    """
    x0, y0, x1, y1 = rect
    dx, dy = min(amount, (x1 - x0) / 4), min(amount, (y1 - y0) / 4)
    return np.array([x0 + dx, y0 + dy, x1 - dx, y1 - dy])


def layout_tree(
    tree: Tree, weights: np.ndarray, rect: np.ndarray, method: str, padding: float
) -> tuple[np.ndarray, np.ndarray]:
    """Drawn rectangles (M, 4) and depths (M,) of all nodes; weights (M,) already summed up.

    Each node's cell is inset by padding / 2 and its children are laid out inside that inset by
    padding / 2 again, so siblings and a group's border are padding apart (less in small cells).
    """
    count = len(tree.parent)
    rects = np.full((count, 4), np.nan)
    depth = np.zeros(count, np.int64)
    order = np.argsort(tree.parent[1:], kind="stable") + 1
    starts = np.searchsorted(tree.parent[order], np.arange(count + 1))
    rects[0] = _inset(rect, padding / 2)
    for node in range(count):  # parents precede children, so each node is placed before its own
        children = order[starts[node] : starts[node + 1]]
        children = children[weights[children] > 0.0]
        if len(children) == 0 or np.isnan(rects[node, 0]):
            continue
        depth[children] = depth[node] + 1
        inner = _inset(rects[node], padding / 2)
        if method == "squarified":
            names = [tree.names[c] for c in children]
            rank = sorted(range(len(children)), key=lambda k: (-weights[children[k]], names[k]))
            children = children[rank]
            area = (inner[2] - inner[0]) * (inner[3] - inner[1])
            cells = squarify(weights[children] * (area / weights[children].sum()), inner)
        else:
            cells = slice_and_dice(weights[children], inner, along_x=depth[node] % 2 == 0)
        for child, cell in zip(children, cells, strict=True):
            rects[child] = _inset(cell, padding / 2)
    return rects, depth


def summed(tree: Tree, leaf_weights: np.ndarray) -> np.ndarray:
    """(M,) weights of all nodes: leaves' own, groups' the sum over their leaves."""
    weights = np.zeros(len(tree.parent))
    weights[tree.leaves] = leaf_weights
    for node in range(len(tree.parent) - 1, 0, -1):  # children come after their parents
        weights[tree.parent[node]] += weights[node]
    return weights
