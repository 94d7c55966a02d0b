"""Effect regions: the pixels an effect changes, so its error is not averaged over the rest.

The region of a stack is every pixel where the converged stack differs from the converged stack
without one of its effects by more than THRESHOLD in any colour channel (linear values). For an
effect alone that is the pixels the effect touches; for all effects together, their union.
"""

from __future__ import annotations

import numpy as np

THRESHOLD = 1.0 / 255.0
"""Linear difference in any colour channel above which a pixel is the effect's (one 8-bit step)."""


def effect_region(
    converged: np.ndarray, without: list[np.ndarray], threshold: float = THRESHOLD
) -> np.ndarray:
    """(H, W) bool: where converged differs from any of the without images by over threshold."""
    mask = np.zeros(converged.shape[:2], dtype=bool)
    for other in without:
        difference = np.abs(converged[..., :3].astype(np.float64) - other[..., :3])
        mask |= np.max(difference, axis=-1) > threshold
    return mask
