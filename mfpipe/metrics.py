"""Image error metrics on linear float RGB(A) images (alpha is ignored; peak value 1.0).

RMSE, PSNR, mean and max absolute error are computed here in float64; SSIM comes from
scikit-image (Wang et al. 2004, Gaussian-weighted, on linear RGB with data range 1); FLIP comes
from NVIDIA's `flip-evaluator` (LDR FLIP on the sRGB-encoded images), when it is installed.

RMSE, PSNR, SSIM and FLIP take an optional boolean (H, W) mask: the error over those pixels
only (SSIM and FLIP: the mean of their per-pixel maps over the mask), so an effect that changes
a few pixels is not averaged away by the many it leaves alone. An empty mask gives NaN.
"""

from __future__ import annotations

import math
import os

import numpy as np

from mfpipe.srgb import linear_to_srgb


def _rgb(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The colour channels of two same-sized images as float64."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        raise ValueError(f"images differ in shape: {a.shape} vs {b.shape}")
    return a[..., :3].astype(np.float64), b[..., :3].astype(np.float64)


def mean_abs(a: np.ndarray, b: np.ndarray) -> float:
    """Mean absolute difference over pixels and colour channels."""
    x, y = _rgb(a, b)
    return float(np.mean(np.abs(x - y)))


def max_abs(a: np.ndarray, b: np.ndarray) -> float:
    """Largest absolute difference of any colour channel of any pixel."""
    x, y = _rgb(a, b)
    return float(np.max(np.abs(x - y)))


def masked_mean(values: np.ndarray, mask: np.ndarray | None) -> float:
    """Mean of an (H, W) or (H, W, C) map over the pixels of mask (all pixels when None)."""
    if mask is None:
        return float(np.mean(values))
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != values.shape[:2]:
        raise ValueError(f"mask of shape {mask.shape} for an image of {values.shape[:2]}")
    return float(np.mean(values[mask])) if mask.any() else math.nan


def rmse(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Root mean squared difference over pixels (those of mask) and colour channels."""
    x, y = _rgb(a, b)
    return math.sqrt(masked_mean((x - y) ** 2, mask))


def psnr_of(error: float) -> float:
    """PSNR in dB of an RMSE for peak 1.0: inf for 0, NaN for NaN."""
    if math.isnan(error):
        return math.nan
    return math.inf if error == 0.0 else 20.0 * math.log10(1.0 / error)


def psnr(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Peak signal-to-noise ratio in dB for peak 1.0 (over mask); inf for identical images."""
    return psnr_of(rmse(a, b, mask))


def share_over(a: np.ndarray, b: np.ndarray, tolerance: float) -> float:
    """Share of pixels (0..1) where any colour channel differs by more than tolerance."""
    x, y = _rgb(a, b)
    return float(np.mean(np.max(np.abs(x - y), axis=-1) > tolerance))


SSIM_SIGMA = 1.5
SSIM_PAD = int(3.5 * SSIM_SIGMA + 0.5)
"""Border skimage leaves out of the mean SSIM (half its Gaussian window); ssim_map marks it."""


def ssim_map(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-pixel SSIM (H, W, 3), NaN on the border the window does not fit (as skimage's mean)."""
    from skimage.metrics import structural_similarity

    x, y = _rgb(a, b)
    small = min(x.shape[0], x.shape[1])
    if small < 7:
        raise ValueError(f"SSIM needs images of at least 7x7 pixels, got {x.shape[1]}x{x.shape[0]}")
    _, full = structural_similarity(
        x,
        y,
        data_range=1.0,
        channel_axis=-1,
        gaussian_weights=True,
        sigma=SSIM_SIGMA,
        use_sample_covariance=False,
        full=True,
    )
    out = np.full(full.shape, np.nan)
    pad = SSIM_PAD
    out[pad:-pad, pad:-pad] = full[pad:-pad, pad:-pad]
    return out


def ssim(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean structural similarity (1 = identical), Gaussian window, over the RGB channels and
    the pixels of mask (skimage's mean SSIM when mask is None)."""
    values = ssim_map(a, b)
    inside = ~np.isnan(values[..., 0])
    return masked_mean(values, inside if mask is None else inside & np.asarray(mask, bool))


def flip_available() -> bool:
    """Whether NVIDIA's FLIP (package flip-evaluator) can be used."""
    try:
        import flip_evaluator  # noqa: F401
    except ImportError:
        return False
    return True


def flip_map(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """Per-pixel LDR-FLIP error (H, W) of the sRGB-encoded images (needs flip-evaluator)."""
    # flip-evaluator's OpenMP threads spin while they wait: beside renders or Dask workers on
    # the same cores a small image then takes several times as long. libgomp reads this when
    # the module loads; a value the user set is kept.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import flip_evaluator

    x, y = _rgb(reference, test)
    ref = linear_to_srgb(x).astype(np.float32)
    out = linear_to_srgb(y).astype(np.float32)
    error, _, _ = flip_evaluator.evaluate(ref, out, "LDR", inputsRGB=True, applyMagma=False)
    return np.asarray(error, dtype=np.float64)[..., 0]


def flip(reference: np.ndarray, test: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean LDR-FLIP error (0 = identical) of the sRGB-encoded images over the pixels of mask."""
    return masked_mean(flip_map(reference, test), mask)
