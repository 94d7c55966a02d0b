"""Colormaps as small tables of sRGB control points, interpolated linearly in sRGB."""

from __future__ import annotations

import numpy as np


def _hex(*codes: str) -> np.ndarray:
    """'#rrggbb' strings -> (K, 3) float64 sRGB in [0, 1]."""
    return np.array([[int(c[k : k + 2], 16) / 255.0 for k in (1, 3, 5)] for c in codes])


CONTINUOUS: dict[str, np.ndarray] = {
    # viridis and magma (van der Walt, Smith, Firing; CC0), 11 evenly spaced stops as tabulated
    # in bokeh.palettes (Viridis11, Magma11) from matplotlib's _cm_listed.py.
    "viridis": _hex(
        "#440154", "#482374", "#404387", "#345E8D", "#29788E", "#208F8C",
        "#22A784", "#42BE71", "#79D151", "#BADE27", "#FDE724",
    ),
    "magma": _hex(
        "#000003", "#140D35", "#3B0F6F", "#63197F", "#8C2980", "#B53679",
        "#DD4968", "#F66E5B", "#FD9F6C", "#FDCD90", "#FBFCBF",
    ),
    # ColorBrewer RdBu, 11 classes (Cynthia Brewer, Apache 2.0): red (low), white, blue (high).
    "rdbu": _hex(
        "#67001f", "#b2182b", "#d6604d", "#f4a582", "#fddbc7", "#f7f7f7",
        "#d1e5f0", "#92c5de", "#4393c3", "#2166ac", "#053061",
    ),
}  # fmt: skip
"""Continuous colormaps by name: (K, 3) sRGB stops at evenly spaced positions in [0, 1]."""

CATEGORICAL: np.ndarray = _hex(
    # Tableau 10 (Maureen Stone, 2016) without its grey, which would read as "missing".
    "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
    "#edc948", "#b07aa1", "#ff9da7", "#9c755f",
)  # fmt: skip
"""(9, 3) sRGB colours for categories, most frequent category first."""


def sample(name: str, t: np.ndarray) -> np.ndarray:
    """sRGB colours (N, 3) of a continuous colormap at positions t (N,) in [0, 1]."""
    stops = CONTINUOUS[name]
    position = np.clip(t, 0.0, 1.0) * (len(stops) - 1)
    low = np.minimum(position.astype(np.int64), len(stops) - 2)
    frac = (position - low)[:, None]
    return stops[low] * (1.0 - frac) + stops[low + 1] * frac


def srgb_to_linear(srgb: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) on an array of any shape."""
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
