"""Uniform white-noise samples: the baseline kernel and the dart source for Poisson throwing."""

import numpy as np

from mfpipe.kernels.validation import check_count, check_seed


def draw_square(rng: np.random.Generator, k: int) -> np.ndarray:
    """Draw (k, 2) uniform points in [-0.5, 0.5)^2 from ``rng``."""
    return rng.random((k, 2)) - 0.5


def draw_disc(rng: np.random.Generator, k: int) -> np.ndarray:
    """Draw (k, 2) uniform points in the unit disc by sqrt-radius polar sampling from ``rng``."""
    u = rng.random((k, 2))
    radius = np.sqrt(u[:, 0])
    theta = 2.0 * np.pi * u[:, 1]
    return np.column_stack((radius * np.cos(theta), radius * np.sin(theta)))


def uniform_square(n: int, seed: int = 0) -> np.ndarray:
    """Return n seeded uniform points in [-0.5, 0.5]^2."""
    return draw_square(np.random.default_rng(check_seed(seed)), check_count(n))


def uniform_disc(n: int, seed: int = 0) -> np.ndarray:
    """Return n seeded uniform points in the unit disc."""
    return draw_disc(np.random.default_rng(check_seed(seed)), check_count(n))
