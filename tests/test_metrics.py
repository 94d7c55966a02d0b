"""Metrics: known values on constructed images, and agreement with their definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mfpipe import metrics


def images() -> tuple[np.ndarray, np.ndarray]:
    """A random image and the same image with a known constant offset of 0.1 in one channel."""
    rng = np.random.default_rng(3)
    a = rng.uniform(0.1, 0.8, (32, 40, 4)).astype(np.float32)
    b = a.copy()
    b[..., 0] += 0.1
    return a, b


def test_constant_offset_values() -> None:
    """An offset of 0.1 in one of three channels: MAE 0.1/3, max 0.1, RMSE 0.1/sqrt(3)."""
    a, b = images()
    assert metrics.mean_abs(a, b) == pytest.approx(0.1 / 3, rel=1e-5)
    assert metrics.max_abs(a, b) == pytest.approx(0.1, rel=1e-5)
    assert metrics.rmse(a, b) == pytest.approx(0.1 / math.sqrt(3), rel=1e-5)
    assert metrics.psnr(a, b) == pytest.approx(20 * math.log10(math.sqrt(3) / 0.1), rel=1e-5)
    assert metrics.share_over(a, b, 0.05) == 1.0 and metrics.share_over(a, b, 0.2) == 0.0


def test_identical_images() -> None:
    """Zero errors, infinite PSNR, SSIM 1."""
    a, _ = images()
    assert metrics.rmse(a, a) == 0.0 and metrics.psnr(a, a) == math.inf
    assert metrics.ssim(a, a) == pytest.approx(1.0)


def test_alpha_is_ignored() -> None:
    """Only colour counts: a different alpha channel is no error."""
    a, _ = images()
    b = a.copy()
    b[..., 3] = 0.0
    assert metrics.max_abs(a, b) == 0.0


def test_ssim_drops_with_noise_and_refuses_tiny_images() -> None:
    """More noise, lower SSIM; images under 7x7 cannot be windowed."""
    a, _ = images()
    rng = np.random.default_rng(0)
    low = metrics.ssim(a, a + rng.normal(0, 0.01, a.shape))
    high = metrics.ssim(a, a + rng.normal(0, 0.1, a.shape))
    assert 1.0 > low > high
    with pytest.raises(ValueError, match="7x7"):
        metrics.ssim(a[:5, :5], a[:5, :5])


def test_shape_mismatch_is_an_error() -> None:
    """Comparing images of different sizes is a mistake, not a broadcast."""
    a, _ = images()
    with pytest.raises(ValueError, match="differ in shape"):
        metrics.rmse(a, a[:-1])


@pytest.mark.skipif(not metrics.flip_available(), reason="flip-evaluator is not installed")
def test_flip_zero_for_identical_and_positive_for_different() -> None:
    """FLIP: 0 for the same image, grows with the difference."""
    a, b = images()
    assert metrics.flip(a, a) == pytest.approx(0.0, abs=1e-6)
    assert metrics.flip(a, b) > metrics.flip(a, a + 0.01)
