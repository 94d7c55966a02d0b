"""Effect regions: the pixels an effect changes, so its error is not averaged over the rest.

The region of an effect is every pixel where the converged effect alone differs from the
pipeline without any effect by more than THRESHOLD in any colour channel (linear values); the
region of a stack of several effects is the union of theirs. (Measuring each effect against
the stack without it would need a converged render of every such stack; the effect alone reuses
the references the single-effect stacks need anyway.)
"""

from __future__ import annotations

import numpy as np

THRESHOLD = 1.0 / 255.0
"""Linear difference in any colour channel above which a pixel is the effect's (one 8-bit step)."""


def effect_region(
    pairs: list[tuple[np.ndarray, np.ndarray]], threshold: float = THRESHOLD
) -> np.ndarray:
    """(H, W) bool: where the first image of any (with, without) pair differs from the second
    by over threshold in any colour channel."""
    mask = np.zeros(pairs[0][0].shape[:2], dtype=bool)
    for with_effect, without in pairs:
        difference = np.abs(with_effect[..., :3].astype(np.float64) - without[..., :3])
        mask |= np.max(difference, axis=-1) > threshold
    return mask
