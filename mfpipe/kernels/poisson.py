"""Poisson-disc (blue-noise) sets by vectorised dart throwing, always exactly n points.

The points are a pure function of (n, seed, radius): batches of darts from one generator, each
dart kept when no kept point is nearer than the radius and no earlier kept dart of its batch
is within it. Which structure finds the neighbours (a cell grid, or k-d trees when the radius
is too small for a grid of reasonable size) changes the time, not the points: both apply
scipy's k-d tree distance tests, ``d = dx*dx + dy*dy`` rounded as written, against
``radius*radius`` (query: d < r*r and sqrt(d) < r; query_pairs: d <= r*r), which is what the
first version (one k-d tree over all kept points per batch) did; tests/test_hard_kernels.py
keeps that version as the reference.
"""

import math
import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from scipy.spatial import cKDTree

from mfpipe.kernels.uniform import draw_disc, draw_square
from mfpipe.kernels.validation import check_count, check_positive, check_seed

PACKING = 0.7  # n points at this radius are ~70 % of the dart-throwing (RSA) jamming count
SHRINK = 0.95  # geometric radius reduction when a radius cannot hold n points
DARTS_PER_POINT = 30  # darts thrown at one radius (plus a floor) before it is judged too large
DART_FLOOR = 1000
MIN_BATCH = 64
SMALL_BATCH = 4096  # darts checked against the grid in one step, not cell by cell
MIN_PART = 1 << 16  # darts per thread, at least, in the large steps
MAX_WORKERS = 4
PAIR_CHUNK = 1 << 18  # candidate pairs tested at once
GRID_CELLS_PER_POINT = 16  # a cell grid larger than this (plus GRID_CELLS_FLOOR) uses k-d trees
GRID_CELLS_FLOOR = 1 << 20
CELL_MARGIN = 1e-6  # relative room in cell sizes for rounding in coordinates and distances

Sampler = Callable[[np.random.Generator, int], np.ndarray]
Box = tuple[float, float]  # (lowest coordinate, side) of a square holding every dart


def poisson_radius(n: int, area: float = 1.0) -> float:
    """Target minimum distance 0.7*sqrt(area/n) for n points in a domain of ``area``."""
    return PACKING * math.sqrt(check_positive(area, "area") / check_count(n))


def poisson_square(n: int, seed: int = 0, radius: float | None = None) -> tuple[np.ndarray, float]:
    """Return (n Poisson-disc points in [-0.5, 0.5)^2, the min-distance radius finally used)."""
    n = check_count(n)
    start = poisson_radius(n, 1.0) if radius is None else check_positive(radius, "radius")
    return _dart_throw(n, check_seed(seed), start, draw_square, (-0.5, 1.0))


def poisson_disc(n: int, seed: int = 0, radius: float | None = None) -> tuple[np.ndarray, float]:
    """Return (n Poisson-disc points in the unit disc, the min-distance radius finally used)."""
    n = check_count(n)
    start = poisson_radius(n, math.pi) if radius is None else check_positive(radius, "radius")
    return _dart_throw(n, check_seed(seed), start, draw_disc, (-1.0, 2.0))


def _dart_throw(
    n: int, seed: int, radius: float, sample: Sampler, box: Box
) -> tuple[np.ndarray, float]:
    """Throw batches of darts, keep those >= radius from all kept ones; shrink radius when stuck."""
    rng = np.random.default_rng(seed)
    kept = _KeptPoints(n, box)
    budget = DARTS_PER_POINT * n + DART_FLOOR
    thrown = 0
    while kept.count < n:
        if thrown >= budget:
            radius *= SHRINK
            thrown = 0
        batch = max(MIN_BATCH, 2 * (n - kept.count))
        darts = sample(rng, batch)
        thrown += batch
        darts = darts[kept.clear_of(darts, radius)]
        darts = darts[_first_come_separated(darts, radius, box)]
        kept.add(darts[: n - kept.count])
    return kept.points, radius


def _rejecting(radius: float) -> float:
    """The largest squared distance d that rejects a dart near a kept point.

    cKDTree.query(darts, distance_upper_bound=radius) finds a point when d < radius*radius
    and returns sqrt(d), which rejects the dart when < radius: both tests keep every d up to
    some largest double, this one.
    """
    if radius * radius == 0.0:  # underflow: d < 0 finds nothing
        return -1.0
    bound = np.nextafter(radius * radius, 0.0)
    while not np.sqrt(bound) < radius:
        bound = np.nextafter(bound, 0.0)
    return float(bound)


class _KeptPoints:
    """The kept points, with a neighbour index: a cell grid, or k-d trees for tiny radii.

    The grid's cells are a little under radius / sqrt(2) wide, so two kept points (at least
    the radius apart) never share one and a dart's rejecting points lie within two cells. The
    grid holds each point's coordinates in its cell (NaN where empty: NaN distances reject
    nothing).
    """

    def __init__(self, n: int, box: Box) -> None:
        self.all = np.empty((n, 2), dtype=np.float64)
        self.count = 0
        self.low, self.side = box
        self.max_cells = GRID_CELLS_PER_POINT * n + GRID_CELLS_FLOOR
        self.radius = math.nan  # the radius the index was built for (NaN: not indexed yet)
        self.grid: tuple[np.ndarray, np.ndarray] | None = None  # (x, y) per cell
        self.trees: list[cKDTree] = []

    @property
    def points(self) -> np.ndarray:
        """The kept points in the order they were kept."""
        return self.all[: self.count]

    def add(self, points: np.ndarray) -> None:
        """Append points (each at least the radius from the kept ones and from each other)."""
        start = self.count
        self.all[start : start + len(points)] = points
        self.count += len(points)
        if math.isnan(self.radius):  # not indexed yet: clear_of indexes all at once
            return
        if self.grid is not None:
            self._grid_insert(points)
        elif len(points):
            while self.trees and self.trees[-1].n <= 2 * len(points):
                points = np.concatenate((self.trees.pop().data, points))
            self.trees.append(cKDTree(points))

    def clear_of(self, darts: np.ndarray, radius: float) -> np.ndarray:
        """Mask of the darts with no kept point nearer than radius (all of them if none kept)."""
        clear = np.ones(len(darts), dtype=bool)
        if not self.count or not len(darts):
            return clear
        if radius != self.radius:
            self._reindex(radius)
        if self.grid is None:
            for tree in self.trees:  # decreasing size: most darts are rejected by the first
                open_ = np.flatnonzero(clear)
                nearest, _ = tree.query(darts[open_], distance_upper_bound=radius)
                clear[open_[nearest < radius]] = False
            return clear
        flat, bound = self._flat(darts), _rejecting(radius)
        parts = max(1, min(_workers(), len(darts) // MIN_PART))
        bounds = np.linspace(0, len(darts), parts + 1).astype(int)
        masks = _map(
            lambda i: self._clear_part(
                darts[bounds[i] : bounds[i + 1]], flat[bounds[i] : bounds[i + 1]], bound
            ),
            range(parts),
        )
        return np.concatenate(masks)

    def _clear_part(self, darts: np.ndarray, flat: np.ndarray, bound: float) -> np.ndarray:
        """clear_of on the grid for darts in cells flat; bound is _rejecting(radius)."""
        gx, gy = self.grid
        x, y = darts[:, 0], darts[:, 1]
        if len(darts) <= SMALL_BATCH:  # one gather of every dart's 5 x 5 cells
            cells = flat[:, None] + np.array(self.offsets)
            dx, dy = gx.take(cells) - x[:, None], gy.take(cells) - y[:, None]
            return ~np.any(dx * dx + dy * dy <= bound, axis=1)
        clear = np.ones(len(darts), dtype=bool)
        open_ = np.arange(len(darts))
        for offset in self.offsets:  # nearest cells first; each pass drops the rejected darts
            dx = gx.take(flat + offset) - x
            dy = gy.take(flat + offset) - y
            far = ~(dx * dx + dy * dy <= bound)  # NaN (an empty cell) is far
            if not far.all():
                clear[open_[~far]] = False
                open_, flat, x, y = open_[far], flat[far], x[far], y[far]
                if not len(open_):
                    break
        return clear

    def _reindex(self, radius: float) -> None:
        """Index the kept points for this radius: a grid if it is small enough, else trees."""
        self.radius = radius
        self.cell = radius / math.sqrt(2.0) * (1.0 - CELL_MARGIN)
        self.cells = math.ceil(self.side / self.cell) + 1
        self.width = self.cells + 4  # two empty cells on each side for the 5 x 5 window
        self.grid, self.trees = None, []
        if self.width * self.width <= self.max_cells:
            size = self.width * self.width
            self.grid = (np.full(size, np.nan), np.full(size, np.nan))
            steps = [(i, j) for i in range(-2, 3) for j in range(-2, 3)]
            steps.sort(key=lambda s: s[0] * s[0] + s[1] * s[1])  # nearest cells reject first
            self.offsets = [i * self.width + j for i, j in steps]
            self._grid_insert(self.points)
        else:
            self.trees = [cKDTree(self.points)]

    def _flat(self, points: np.ndarray) -> np.ndarray:
        """Flat grid index of each point's cell."""
        inv = 1.0 / self.cell
        cx = np.clip(np.floor((points[:, 0] - self.low) * inv), 0, self.cells - 1)
        cy = np.clip(np.floor((points[:, 1] - self.low) * inv), 0, self.cells - 1)
        return (cx.astype(np.int64) + 2) * self.width + (cy.astype(np.int64) + 2)

    def _grid_insert(self, points: np.ndarray) -> None:
        """Enter points into the grid (one per cell, as their spacing guarantees)."""
        gx, gy = self.grid
        flat = self._flat(points)
        if not np.all(np.isnan(gx[flat])):
            raise RuntimeError("Poisson grid: two points closer than the radius share a cell")
        gx[flat] = np.arange(len(flat))  # a cell named twice keeps only one of the indices
        if not np.array_equal(gx[flat], np.arange(len(flat))):
            raise RuntimeError("Poisson grid: two points closer than the radius share a cell")
        gx[flat], gy[flat] = points[:, 0], points[:, 1]


def _first_come_separated(darts: np.ndarray, radius: float, box: Box) -> np.ndarray:
    """Mask keeping each dart unless an earlier kept dart of the batch lies within ``radius``.

    Pairs are those of cKDTree.query_pairs(radius) (d <= radius*radius); the greedy pass in
    dart order is computed in rounds: a dart whose earlier neighbours are all decided is kept
    if none of them was kept, else dropped (the first undecided dart is always decidable, and
    darts in random order leave only short chains of undecided ones).
    """
    keep = np.ones(len(darts), dtype=bool)
    if len(darts) < 2:
        return keep
    first, second = _close_pairs(darts, radius, box)
    undecided = np.zeros(len(darts), dtype=bool)
    undecided[second] = True
    while len(first):
        dropped = np.zeros(len(darts), dtype=bool)
        dropped[second[keep[first] & ~undecided[first]]] = True
        waiting = np.zeros(len(darts), dtype=bool)
        waiting[second[undecided[first]]] = True
        keep[dropped] = False
        undecided &= waiting & ~dropped
        live = undecided[second] & (keep[first] | undecided[first])
        first, second = first[live], second[live]
    return keep


def _close_pairs(darts: np.ndarray, radius: float, box: Box) -> tuple[np.ndarray, np.ndarray]:
    """(first, second) indices, first < second, of the dart pairs with d <= radius*radius.

    Many darts: cells just over the radius wide, the darts sorted by cell, each paired with
    the later ones of its own cell and those of four of its eight neighbour cells (the other
    four pair with it from theirs). Few darts over many cells: cKDTree.query_pairs, whose
    test this is.
    """
    m = len(darts)
    low, side = box
    cell = radius * (1.0 + CELL_MARGIN)
    cells = math.ceil(side / cell) + 1
    width = cells + 2
    if width * width > 8 * m + 4096:
        pairs = cKDTree(darts).query_pairs(radius, output_type="ndarray")
        return pairs[:, 0], pairs[:, 1]
    inv = 1.0 / cell
    cx = np.clip(np.floor((darts[:, 0] - low) * inv), 0, cells - 1).astype(np.int64) + 1
    cy = np.clip(np.floor((darts[:, 1] - low) * inv), 0, cells - 1).astype(np.int64) + 1
    key = cx * width + cy
    order = np.argsort(key)  # any order within a cell: the pairs are a set
    key = key[order]
    xs, ys = darts[order, 0], darts[order, 1]
    count = np.bincount(key, minlength=width * width)
    start = np.cumsum(count) - count

    def test(p: np.ndarray, q: np.ndarray, out: list[tuple[np.ndarray, np.ndarray]]) -> None:
        for lo in range(0, len(p), PAIR_CHUNK):  # chunks keep the temporaries small
            pc, qc = p[lo : lo + PAIR_CHUNK], q[lo : lo + PAIR_CHUNK]
            dx = xs[pc] - xs[qc]
            dy = ys[pc] - ys[qc]
            close = dx * dx + dy * dy <= radius * radius
            out.append((pc[close], qc[close]))

    def same_cell(_: int) -> list[tuple[np.ndarray, np.ndarray]]:
        out: list[tuple[np.ndarray, np.ndarray]] = []
        p, step = np.arange(m), 1
        while len(p):  # sorted positions p and p + step in one cell
            p = p[p < m - step]
            p = p[key[p + step] == key[p]]
            test(p, p + step, out)
            step += 1
        return out

    def next_cell(offset: int) -> list[tuple[np.ndarray, np.ndarray]]:
        out: list[tuple[np.ndarray, np.ndarray]] = []
        neighbour = key + offset
        k, first = count[neighbour], start[neighbour]
        p, layer = np.flatnonzero(k), 0
        while len(p):  # the layer-th dart of the neighbour cell
            test(p, first[p] + layer, out)
            layer += 1
            p = p[k[p] > layer]
        return out

    groups = _map(
        lambda offset: next_cell(offset) if offset else same_cell(0),
        (0, 1, width - 1, width, width + 1),
        parallel=m >= MIN_PART,
    )
    none = [np.empty(0, dtype=np.intp)]
    p = np.concatenate([p for group in groups for p, _ in group] or none)
    q = np.concatenate([q for group in groups for _, q in group] or none)
    del groups  # (the pair arrays are large: keep one copy at a time)
    a, b = order[p], order[q]
    del p, q
    first = np.minimum(a, b)
    return first, np.maximum(a, b, out=b)


def _workers() -> int:
    """Threads for the large steps: the usable cores, at most MAX_WORKERS."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_WORKERS, cores))


def _map(fn: Callable, items, parallel: bool = True) -> list:
    """[fn(item) for item in items], on threads when there are several cores (numpy releases
    the GIL in its array loops); the results, and so the points, do not depend on it."""
    items = list(items)
    workers = min(_workers(), len(items)) if parallel else 1
    if workers < 2:
        return [fn(item) for item in items]
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(fn, items))
