"""Colormaps: matplotlib's tables of sRGB colours, interpolated linearly in sRGB.

A colour of a continuous map at t in [0, 1] is matplotlib's at t: its lookup table has N entries
at t = k / (N - 1) (matplotlib's own colormap(k / (N - 1)) is entry k), and between two entries
mfpipe blends them linearly, where matplotlib would take the lower one.
"""

from __future__ import annotations

from functools import cache

import numpy as np

MATPLOTLIB_NAMES: dict[str, str] = {"viridis": "viridis", "magma": "magma", "rdbu": "RdBu"}
"""mfpipe's continuous colormap names (the schema's) -> matplotlib's.

viridis and magma (van der Walt, Smith, Firing; CC0) are perceptually uniform and sequential;
rdbu is ColorBrewer's RdBu (Cynthia Brewer, Apache 2.0), diverging: red (low), white, blue
(high), which is matplotlib's orientation too.
"""


def _hex(*codes: str) -> np.ndarray:
    """'#rrggbb' strings -> (K, 3) float64 sRGB in [0, 1]."""
    return np.array([[int(c[k : k + 2], 16) / 255.0 for k in (1, 3, 5)] for c in codes])


CATEGORICAL: np.ndarray = _hex(
    # Tableau 10 (Maureen Stone, 2016) without its grey, which would read as "missing".
    # matplotlib's tab10 is the older Tableau palette (#1f77b4, ...), so the table is kept here.
    "#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
    "#edc948", "#b07aa1", "#ff9da7", "#9c755f",
)  # fmt: skip
"""(9, 3) sRGB colours for categories, most frequent category first."""


@cache
def stops(name: str) -> np.ndarray:
    """A continuous colormap's table: (N, 3) float64 sRGB at evenly spaced t in [0, 1].

    matplotlib is imported here, on first use, and only its colormap registry (no pyplot, no
    backend).
    """
    import matplotlib

    cmap = matplotlib.colormaps[MATPLOTLIB_NAMES[name]]
    table = np.asarray(cmap(np.arange(cmap.N)), np.float64)[:, :3]  # integers index the table
    table.flags.writeable = False
    return table


def sample(name: str, t: np.ndarray) -> np.ndarray:
    """sRGB colours (..., 3) of a continuous colormap at positions t (...), clipped to [0, 1]."""
    table = stops(name)
    position = np.clip(t, 0.0, 1.0) * (len(table) - 1)
    low = np.minimum(position.astype(np.int64), len(table) - 2)
    frac = (position - low)[..., None]
    return table[low] * (1.0 - frac) + table[low + 1] * frac


LISTED_LIMIT = 256
"""A matplotlib ListedColormap of fewer colours is a palette (tab10, Set3, ...); the others
(viridis has 256 entries) are continuous and sampled per category."""


def palette(name: str, count: int) -> np.ndarray:
    """(K, 3) sRGB colours of a matplotlib colormap for count categories: a listed palette's
    own colours in order (K = its length), or a continuous map at count evenly spaced points
    (K = count, each category a distinct colour)."""
    import matplotlib
    from matplotlib.colors import ListedColormap

    cmap = matplotlib.colormaps[name]
    if isinstance(cmap, ListedColormap) and cmap.N < LISTED_LIMIT:
        return np.asarray(cmap.colors, np.float64)[:, :3]
    return np.asarray(cmap(np.linspace(0.0, 1.0, max(count, 1))), np.float64)[:, :3]
