"""Image error metrics on linear float RGB(A) images (alpha is ignored; peak value 1.0).

RMSE, PSNR, mean and max absolute error are computed here in float64; SSIM comes from
scikit-image (Wang et al. 2004, Gaussian-weighted, on linear RGB with data range 1); FLIP comes
from NVIDIA's `flip-evaluator` (LDR FLIP on the sRGB-encoded images), when it is installed.
"""

from __future__ import annotations

import math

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


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    """Root mean squared difference over pixels and colour channels."""
    x, y = _rgb(a, b)
    return float(np.sqrt(np.mean((x - y) ** 2)))


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """Peak signal-to-noise ratio in dB for peak 1.0; inf for identical images."""
    error = rmse(a, b)
    return math.inf if error == 0.0 else 20.0 * math.log10(1.0 / error)


def share_over(a: np.ndarray, b: np.ndarray, tolerance: float) -> float:
    """Share of pixels (0..1) where any colour channel differs by more than tolerance."""
    x, y = _rgb(a, b)
    return float(np.mean(np.max(np.abs(x - y), axis=-1) > tolerance))


def ssim(a: np.ndarray, b: np.ndarray) -> float:
    """Mean structural similarity (1 = identical), Gaussian window, over the RGB channels."""
    from skimage.metrics import structural_similarity

    x, y = _rgb(a, b)
    small = min(x.shape[0], x.shape[1])
    if small < 7:
        raise ValueError(f"SSIM needs images of at least 7x7 pixels, got {x.shape[1]}x{x.shape[0]}")
    return float(
        structural_similarity(
            x,
            y,
            data_range=1.0,
            channel_axis=-1,
            gaussian_weights=True,
            sigma=1.5,
            use_sample_covariance=False,
        )
    )


def flip_available() -> bool:
    """Whether NVIDIA's FLIP (package flip-evaluator) can be used."""
    try:
        import flip_evaluator  # noqa: F401
    except ImportError:
        return False
    return True


def flip(reference: np.ndarray, test: np.ndarray) -> float:
    """Mean LDR-FLIP error (0 = identical) of the sRGB-encoded images (needs flip-evaluator)."""
    import flip_evaluator

    x, y = _rgb(reference, test)
    ref = linear_to_srgb(x).astype(np.float32)
    out = linear_to_srgb(y).astype(np.float32)
    _, mean_error, _ = flip_evaluator.evaluate(ref, out, "LDR", inputsRGB=True, applyMagma=False)
    return float(mean_error)

