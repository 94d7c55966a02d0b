"""Tiles of one image: each rendered through its window of the one camera, seamless.

A tile's targets hold its pixels and a guard band around them; the plan of a tile is the
image's plan with the targets' size and the window (mfpipe.contract.Plan.window) they cover.
The backends draw the window with the image's window coordinates (warp: the image's snapped
coordinates and planes, only the pixels of the window; moderngl: the whole image's viewport,
scissored to the window, see mfpipe_moderngl.tile_raster), so every fragment is the untiled
image's, and the sub-pixel and lens offsets, already in the image's pixel units, give each
pixel the samples of the untiled image. SSAO takes its rotation and its
off-screen test from the image's pixel coordinates and reads the guard band (its largest
radius on screen) for samples outside the tile. A shadow map does not depend on the camera:
every tile renders the same one for the same frame (the same light sample), so the tiles agree.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from mfpipe.contract import Plan
from mfpipe.plugins import Backend


@dataclass(frozen=True)
class Tile:
    """A pixel rectangle of the image: column x, row y from the top row, its size."""

    index: int
    x: int
    y: int
    width: int
    height: int


def grid(size: tuple[int, int], tile: tuple[int, int]) -> list[Tile]:
    """The tiles covering an image of size, row by row from the top (the last ones cropped)."""
    width, height = size
    tw, th = min(tile[0], width), min(tile[1], height)
    rows = [(y, min(th, height - y)) for y in range(0, height, th)]
    cols = [(x, min(tw, width - x)) for x in range(0, width, tw)]
    return [
        Tile(k, x, y, w, h) for k, ((y, h), (x, w)) in enumerate((r, c) for r in rows for c in cols)
    ]


MAX_BAND = 256
"""The widest guard band drawn: past it a tile sees SSAO samples as off screen, so a poster
whose SSAO reaches farther on screen (a tall one of the default city) is not exact near tile
borders, and says so (drawn_band). A band of the whole reach would cost each
tile (side + 2 reach)^2 pixels of work for side^2 of its own, and shrink the tiles that fit
the memory budget (mfpipe.poster.layout) besides."""


def reach(plan: Plan) -> int:
    """Pixels around a pixel its passes read: SSAO's largest radius on screen (its world radius
    at the near plane, nothing drawn is nearer), 0 without SSAO."""
    uniforms = plan.uniforms.get("ssao")
    if not plan.has("ssao") or uniforms is None:
        return 0
    on_screen = float(uniforms["proj_scale"].value) * float(uniforms["radius"].value)
    return math.ceil(on_screen / max(plan.camera.near, 1e-30)) + 1


def guard_band(plan: Plan) -> int:
    """The guard band a tile is drawn with: the reach, at most MAX_BAND."""
    return min(reach(plan), MAX_BAND)


def drawn_band(plan: Plan) -> int:
    """The guard band a render draws its tiles with (guard_band), warning once where it is
    narrower than SSAO's reach, naming both."""
    band, far = guard_band(plan), reach(plan)
    if far > band:
        warnings.warn(
            f"output.tile: SSAO reaches up to {far} pixels on screen (its radius at the near "
            f"plane) but tiles are drawn with a guard band of {band}: within {far} pixels of a "
            "tile border the AO of near surfaces can differ from the untiled image's (a "
            "smaller image or ssao.radius keeps the tiles exact)",
            stacklevel=2,
        )
    return band


def refusal(plan: Plan) -> str | None:
    """Why this plan cannot be tiled, or None: stochastic rounding's noise is drawn per pixel of
    the target, not of the image."""
    if plan.rounding == "stochastic" and plan.accumulation_format != "rgba32f":
        return "tiles need accumulation rounding nearest (stochastic noise is per target pixel)"
    return None


def buffer_size(size: tuple[int, int], tile: tuple[int, int], band: int) -> tuple[int, int]:
    """The targets of a tile of this size with its guard band on every side, at most the
    image of size (a window is moved inside the image, see window)."""
    return min(tile[0] + 2 * band, size[0]), min(tile[1] + 2 * band, size[1])


def window(
    size: tuple[int, int], tile: Tile, band: int, buffer: tuple[int, int]
) -> tuple[int, int]:
    """The bottom-left image pixel (rows from the bottom) of a tile's targets: the tile less
    its band, moved inside the image (the band is then wider on the inner side)."""
    width, height = size
    bottom = height - tile.y - tile.height  # windows count rows from the bottom
    x = min(max(tile.x - band, 0), width - buffer[0])
    y = min(max(bottom - band, 0), height - buffer[1])
    return x, y


def tile_plan(plan: Plan, tile: Tile, band: int, buffer: tuple[int, int]) -> Plan:
    """The image's plan drawing tile (and its band) into targets of size buffer."""
    x, y = window(plan.size, tile, band, buffer)
    return dataclasses.replace(plan, size=buffer, window=(x, y, *plan.size))


def crop(pixels: np.ndarray, plan: Plan, tile: Tile, band: int) -> np.ndarray:
    """A tile's own pixels (top row first) of its targets' read-back (top row first)."""
    buffer = pixels.shape[1], pixels.shape[0]
    x, y = window(plan.size, tile, band, buffer)
    top = (y + buffer[1]) - (plan.size[1] - tile.y)  # image rows above the tile in the targets
    left = tile.x - x
    return pixels[top : top + tile.height, left : left + tile.width]


def render_tile(
    backend: Backend,
    plan: Plan,
    tile: Tile,
    band: int,
    frames: range | None = None,
    on_frame: Callable[[int], None] | None = None,
) -> np.ndarray:
    """The mean of frames (all n by default) of one tile, float32 (h, w, 4) top row first.

    backend is open on a plan of the targets' size (tile_plan of any tile of this size); the
    first frame of the block runs every pass, and the block is accumulated as a multi-frame
    of its own (weights 1 / (k + 1)), so the whole range gives the untiled image's pixels;
    on_frame is called with the frames accumulated after each.
    """
    frames = range(plan.frames) if frames is None else frames
    width, height = backend.plan.size if backend.plan is not None else plan.size
    backend.update(tile_plan(plan, tile, band, (width, height)))
    for k, i in enumerate(frames):
        dirty = plan.dirty(0 if k == 0 else i)
        backend.render(plan.samples.frame(i), dirty)
        backend.accumulate(1.0 / (k + 1))
        if on_frame is not None:
            on_frame(k + 1)
    backend.sync()
    return np.ascontiguousarray(crop(backend.read("accumulated"), plan, tile, band))
