"""Interleaved spiral kernel of Limberger et al. (2017) for multi-frame SSAO / blur sampling."""

import math
from numbers import Real

import numpy as np

from .validation import check_count


def spiral_kernel(samples_per_frame: int, spiral_turns: float, frames: int) -> np.ndarray:
    """Return (frames, m, 2) (angle, alpha), m=samples_per_frame; frame i gets s(j*frames + i).

    With N = m*frames, sample k is alpha = (k + 0.5)/N, angle = alpha*spiral_turns*2*pi, so every
    frame holds one sample from each of the m equal alpha strata and all frames together hold the
    full N-sample spiral exactly once.
    """
    m = check_count(samples_per_frame, "samples_per_frame")
    n = check_count(frames, "frames")
    if isinstance(spiral_turns, bool) or not isinstance(spiral_turns, Real):
        raise ValueError(f"spiral_turns must be a real number, got {spiral_turns!r}")
    if not math.isfinite(spiral_turns):
        raise ValueError(f"spiral_turns must be finite, got {spiral_turns!r}")
    k = np.arange(m)[None, :] * n + np.arange(n)[:, None]
    alpha = (k + 0.5) / (m * n)
    angle = alpha * float(spiral_turns) * 2.0 * np.pi
    return np.stack((angle, alpha), axis=-1)
