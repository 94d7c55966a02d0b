"""Sampling-kernel choice for an effect: which point set, its seed and the order of its samples."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from mfpipe_schemas.common import Strict

KernelType = Literal["poisson", "halton", "golden_angle", "grid", "uniform", "pmj02"]
"""The sampling kernels mfpipe_kernels makes (its KernelType; a test holds the two equal);
the accuracy study sweeps all."""
KernelOrder = Literal["shuffled", "centre_first", "generated"]


class Kernel(Strict):
    """A 2D point set with one sample per intermediate frame (square for AA, disc otherwise)."""

    type: KernelType = Field(
        "poisson",
        description="Point set: shuffled Poisson disk by default (soft shadows; anti-aliasing "
        "and depth of field default to golden_angle).",
    )
    seed: int = Field(0, ge=0, description="Seed of the generator; same seed, same samples.")
    order: KernelOrder = Field(
        "shuffled",
        description="Sample order: shuffled (every prefix a random subset), centre_first "
        "(early frames near the centre: sharp first, then softening) or as generated.",
    )


class CameraKernel(Kernel):
    """The kernel of the camera's jitters (anti-aliasing's sub-pixel offsets, depth of field's
    lens positions): golden_angle by default, the best of the compared kernels at 64 frames
    against the ray-traced references (benchmarks/kernel_defaults.py)."""

    type: KernelType = Field(
        "golden_angle",
        description="Point set: golden_angle by default (the R2 lattice on the square, the "
        "Vogel spiral on the disc).",
    )


class SpiralKernel(Strict):
    """The SSAO spiral of McGuire et al. 2011, split over the frames as in the paper (Sec. 4.4)."""

    type: Literal["spiral"] = "spiral"
    order: Literal["interleaved", "sequential"] = Field(
        "interleaved",
        description="interleaved: frame i gets s(j*n + i), j < m (near, middle and far samples in "
        "every frame, the paper's order); sequential: frame i gets s(i*m + j) (for comparison).",
    )
    seed: int = Field(0, ge=0, description="Rotates the whole spiral by a seeded angle (0: none).")
