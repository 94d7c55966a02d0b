"""A view's two renderers: the full-size one that accumulates at rest, and a smaller one that
draws the frames shown while the page drags (a quarter of the pixels), sharing the prepared
scene. Both stay open: a new size re-opens a backend, too slow for every drag step. Every
method runs in the render thread (the backends are not thread-safe)."""

from __future__ import annotations

import copy
import math
import warnings
from typing import Any

import numpy as np

from mfpipe import effects, plugins
from mfpipe.scheduler import Renderer

PREVIEW_SCALE = 0.5
"""Width and height of the frames drawn while moving, as shares of the full size."""


PREVIEW_SSAO_SAMPLES = 2
"""SSAO directions per frame while moving (at most): SSAO is the costliest pass of a frame, and
a frame drawn during a drag is replaced as soon as the view rests."""


def sized(data: dict[str, Any], size: tuple[int, int]) -> dict[str, Any]:
    """A copy of pipeline data with its output size replaced."""
    out = copy.deepcopy(data)
    out["output"]["size"] = [int(size[0]), int(size[1])]
    return out


def fit(viewport: tuple[int, int], cap: tuple[int, int]) -> tuple[int, int]:
    """The largest size of the viewport's shape within viewport and cap (both sides)."""
    scale = min(1.0, cap[0] / viewport[0], cap[1] / viewport[1])
    return max(1, round(viewport[0] * scale)), max(1, round(viewport[1] * scale))


def previewed(data: dict[str, Any]) -> dict[str, Any]:
    """The pipeline data a frame drawn while moving renders: the preview size, SSAO with at
    most PREVIEW_SSAO_SAMPLES directions, and the shadow map scaled with the image (the same
    texels per pixel)."""
    small = sized(data, preview_size(tuple(data["output"]["size"])))
    for effect in small.get("effects", []):
        if effect.get("type") == "ssao":
            given = effect.get("samples_per_frame", PREVIEW_SSAO_SAMPLES)
            effect["samples_per_frame"] = min(int(given), PREVIEW_SSAO_SAMPLES)
    return effects.image_scaled(small, PREVIEW_SCALE)


def preview_size(size: tuple[int, int]) -> tuple[int, int]:
    """The size of the frames drawn while moving, for a full size."""
    return max(1, math.ceil(size[0] * PREVIEW_SCALE)), max(1, math.ceil(size[1] * PREVIEW_SCALE))


def startable() -> list[plugins.BackendStatus]:
    """The registered backends that can start here (asked in the render thread: a backend's
    check may make a context current on the thread that asks)."""
    return [status for status in plugins.status() if status.available]


class Renderers:
    """The full renderer of a view and, once the page first drags, its preview renderer."""

    def __init__(
        self, data: dict[str, Any], backend: str | list[str] | None, frames: int | None
    ) -> None:
        self.frames = frames
        self.full = Renderer(data, backend, frames=frames)
        self.preview: Renderer | None = None

    def update(self, data: dict[str, Any]) -> frozenset[str]:
        """The full renderer to data, from frame 0 (the preview is dropped when the scene
        changed: a new one shares the new scene)."""
        acted = self.full.update(data)
        if "scene" in acted:
            self._close_preview()
        return acted

    def preview_frame(self, data: dict[str, Any]) -> np.ndarray:
        """Frame 1 of previewed(data), (H, W, 4) linear RGBA. Its plan's warnings are not
        shown: they repeat the full renderer's, or come of the reduced size itself (an effect
        under a pixel there), which the pipeline did not ask for."""
        small = previewed(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if self.preview is None:
                name = self.full.backend.name
                self.preview = Renderer(small, [name], frames=self.frames, scene=self.full.scene)
            else:
                self.preview.update(small)
        self.preview.step(1)
        return self.preview.image()

    def switch(self, data: dict[str, Any], name: str) -> None:
        """Render data on the backend name from now on (its errors leave the old one)."""
        new = Renderer(data, [name], frames=self.frames, scene=self.full.scene)
        old, self.full = self.full, new
        old.close()
        self._close_preview()

    def depth_at(self, u: float, v: float) -> float | None:
        """The view depth drawn at (u, v) (fractions of the width and height from the top
        left) in the last frame's G-buffer, or None where nothing was drawn."""
        renderer = self.full
        width, height = renderer.plan.size
        x, y = min(int(u * width), width - 1), min(int(v * height), height - 1)
        z = float(renderer.image("depth")[y, x])  # reversed-Z window depth, 0: nothing
        camera = renderer.plan.camera
        if z <= 0.0:
            return None
        return camera.near * camera.far / (z * (camera.far - camera.near) + camera.near)

    def _close_preview(self) -> None:
        if self.preview is not None:
            preview, self.preview = self.preview, None
            preview.close()

    def close(self) -> None:
        """Release both renderers."""
        try:
            self._close_preview()
        finally:
            self.full.close()
