"""Poisson-disc (blue-noise) sets by vectorised dart throwing, always exactly n points."""

import math
from collections.abc import Callable

import numpy as np
from scipy.spatial import cKDTree

from .uniform import draw_disc, draw_square
from .validation import check_count, check_positive, check_seed

PACKING = 0.7  # n points at this radius are ~70 % of the dart-throwing (RSA) jamming count
SHRINK = 0.95  # geometric radius reduction when a radius cannot hold n points
DARTS_PER_POINT = 30  # darts thrown at one radius (plus a floor) before it is judged too large
DART_FLOOR = 1000
MIN_BATCH = 64

Sampler = Callable[[np.random.Generator, int], np.ndarray]


def poisson_radius(n: int, area: float = 1.0) -> float:
    """Target minimum distance 0.7*sqrt(area/n) for n points in a domain of ``area``."""
    return PACKING * math.sqrt(check_positive(area, "area") / check_count(n))


def poisson_square(n: int, seed: int = 0, radius: float | None = None) -> tuple[np.ndarray, float]:
    """Return (n Poisson-disc points in [-0.5, 0.5)^2, the min-distance radius finally used)."""
    n = check_count(n)
    start = poisson_radius(n, 1.0) if radius is None else check_positive(radius, "radius")
    return _dart_throw(n, check_seed(seed), start, draw_square)


def poisson_disc(n: int, seed: int = 0, radius: float | None = None) -> tuple[np.ndarray, float]:
    """Return (n Poisson-disc points in the unit disc, the min-distance radius finally used)."""
    n = check_count(n)
    start = poisson_radius(n, math.pi) if radius is None else check_positive(radius, "radius")
    return _dart_throw(n, check_seed(seed), start, draw_disc)


def _dart_throw(n: int, seed: int, radius: float, sample: Sampler) -> tuple[np.ndarray, float]:
    """Throw batches of darts, keep those >= radius from all kept ones; shrink radius when stuck."""
    rng = np.random.default_rng(seed)
    points = np.empty((0, 2), dtype=np.float64)
    budget = DARTS_PER_POINT * n + DART_FLOOR
    thrown = 0
    while len(points) < n:
        if thrown >= budget:
            radius *= SHRINK
            thrown = 0
        batch = max(MIN_BATCH, 2 * (n - len(points)))
        darts = sample(rng, batch)
        thrown += batch
        if len(points):
            nearest, _ = cKDTree(points).query(darts, distance_upper_bound=radius)
            darts = darts[nearest >= radius]
        darts = darts[_first_come_separated(darts, radius)]
        points = np.concatenate((points, darts[: n - len(points)]))
    return points, radius


def _first_come_separated(darts: np.ndarray, radius: float) -> np.ndarray:
    """Mask keeping each dart unless an earlier kept dart of the batch lies within ``radius``."""
    keep = np.ones(len(darts), dtype=bool)
    if len(darts) < 2:
        return keep
    pairs = cKDTree(darts).query_pairs(radius, output_type="ndarray")
    for first, second in pairs[np.argsort(pairs[:, 1], kind="stable")].tolist():
        if keep[first]:
            keep[second] = False
    return keep
