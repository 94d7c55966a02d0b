"""Deterministic sample tables of the ray tracer: Roberts' R_d Kronecker sequences, float64.

Point k of R_d is ``frac(0.5 + k * (g^-1, ..., g^-d))`` with g the root of ``x^(d+1) = x + 1``:
every prefix of any length is evenly spread over [0, 1)^d (no strata count to choose). The
kernels rotate each table per pixel (and per primary ray) by a hashed toroidal shift
(Cranley-Patterson), which keeps every point uniform, so each estimate is unbiased.
"""

from __future__ import annotations

import numpy as np


def generalized_golden(d: int) -> float:
    """The root g > 1 of x^(d+1) = x + 1 (Newton's method from 2, float64)."""
    g = 2.0
    for _ in range(64):
        g -= (g ** (d + 1) - g - 1.0) / ((d + 1) * g**d - 1.0)
    return g


def kronecker(count: int, d: int) -> np.ndarray:
    """The first count points of R_d, (count, d) float64 in [0, 1)."""
    if count < 1:
        raise ValueError(f"a sample table needs at least one point, got {count}")
    alpha = generalized_golden(d) ** -np.arange(1, d + 1, dtype=np.float64)
    k = np.arange(count, dtype=np.float64)[:, None]
    return np.mod(0.5 + k * alpha, 1.0)
