"""What a ray-traced render is asked for (sample counts) and what it gives (image and cost).

Kept apart from the kernels so that naming the settings (as mfpipe.references does) does not
import warp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Settings:
    """Sample counts of the ray tracer (per pixel: rays; per primary hit: the others)."""

    rays: int = 128
    """Primary rays per pixel (sub-pixel and lens points, R_2)."""
    light_samples: int = 2
    """Shadow rays over the light's disc per primary hit (1 for a hard light)."""
    ao_samples: int = 4
    """Hemisphere rays of the occlusion integral per primary hit."""
    seed: int = 0

    def describe(self) -> dict[str, int]:
        """The settings as data (what a cached reference depends on)."""
        return {
            "rays": self.rays,
            "light_samples": self.light_samples,
            "ao_samples": self.ao_samples,
            "seed": self.seed,
        }


@dataclass(frozen=True)
class Result:
    """A ray-traced image and what it cost."""

    image: np.ndarray
    """(H, W, 4) float32, top row first."""
    rays: int
    """Rays cast: primary ones, and shadow and occlusion rays at each hit (an upper bound:
    shadow rays of samples facing away from the light are skipped)."""
    seconds: float
    """Wall time of the kernels (BVH build included)."""


DEFAULT = Settings()
"""The default sample counts (those of the ray-traced reference)."""
