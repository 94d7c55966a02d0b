"""The shadow pass: light window depth of the frame's light direction (orthographic, S x S)."""

from __future__ import annotations

import numpy as np

from mfpipe.backends.warp.context import Launcher
from mfpipe.backends.warp.raster import Rasterizer, SceneArrays
from mfpipe.contract import Frame


class ShadowPass:
    """A depth map from the light, rasterized like the geometry pass, without offsets.

    Depth only: the map keeps the nearest depth (reversed-Z: the largest) as GL's GREATER
    test does; the shade pass reads its bits.
    """

    def __init__(self, launcher: Launcher, scene: SceneArrays, size: int) -> None:
        self.size = size
        self.raster = Rasterizer(launcher, scene.corners, (size, size), depth_only=True)

    def run(self, frame: Frame) -> None:
        """Clear the map to depth 0 and draw every triangle with the light's view-projection."""
        self.raster.draw(None, frame.light_view_proj)

    def read(self) -> np.ndarray:
        """The map's window depth, float32, top row first."""
        return np.ascontiguousarray(self.raster.depth()[::-1])
