"""Cell-centred regular grid: the deterministic reference kernel (no randomness, seed ignored)."""

import math

import numpy as np

from .ordering import centre_first_indices
from .validation import check_count


def regular_grid(n: int) -> np.ndarray:
    """Return the n cells nearest the centre of a ceil(sqrt(n))^2 cell-centred grid on the pixel."""
    n = check_count(n)
    side = math.isqrt(n - 1) + 1
    centres = (np.arange(side, dtype=np.float64) - (side - 1) / 2.0) / side
    xs, ys = np.meshgrid(centres, centres, indexing="xy")
    cells = np.column_stack((xs.ravel(), ys.ravel()))
    return cells[centre_first_indices(cells)[:n]]
