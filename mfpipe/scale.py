"""The scene scale: the one length that every `auto` default given in world units is a share of.

The scale is the horizontal diagonal of a footprint (the x-y extent of the data), so a city in
metres and a continent in metres get the same picture from the same defaults: every length a
default sets (mapped heights, the SSAO radius and bias, the shadow test's constant bias) grows
with the data, and the auto camera, clip planes and ground are fitted to the data already.
A scene with no horizontal extent (a vertical line) falls back to its height.
"""

from __future__ import annotations

import numpy as np

HEIGHT_SHARE = 0.1
"""An auto height range is 0 .. this share of its layer's footprint diagonal."""
SSAO_RADIUS_SHARE = 0.04
"""An auto SSAO radius is this share of the scene scale (12 m on the built-in 300 m city)."""
SSAO_BIAS_SHARE = 0.01
"""An auto SSAO bias is this share of the SSAO radius (the former 0.01 for radius 1)."""
SHADOW_BIAS_SHARE = 1e-4
"""An auto shadow bias is this share of the scene's diameter, the depth range of the light's
map (a constant of 1e-4 in window depth)."""
LEAST_VISIBLE_HEIGHT = 1e-3
"""A mapped height range under this share of its layer's footprint diagonal is warned about."""
SMALLEST_SCALE = 1e-9
"""The scale of a scene without extent (a single point)."""


def scene_scale(bounds: np.ndarray) -> float:
    """The horizontal diagonal of (2, 3) or (2, 2) bounds; their height where that is 0."""
    lo, hi = np.asarray(bounds, np.float64)
    horizontal = float(np.hypot(hi[0] - lo[0], hi[1] - lo[1]))
    vertical = float(hi[2] - lo[2]) if len(lo) > 2 else 0.0
    return max(horizontal if horizontal > 0.0 else vertical, SMALLEST_SCALE)


def auto_height_range(scale: float) -> tuple[float, float]:
    """The auto height range of a layer whose footprint has this scale."""
    return 0.0, HEIGHT_SHARE * scale
