"""A tile's geometry pass with the whole image's rasterization: the untiled G-buffer's bits.

llvmpipe sets up a triangle's planes (depth, 1/w, the varyings) relative to the target's
origin and evaluates them at the pixel's target coordinates, and computes the window
coordinates it snaps to its sub-pixel grid with the viewport's offset in the same sum; drawn
through a viewport moved by a tile's window, the planes, and so the interpolated positions
and depths, differ from the image's in the last bits, and now and then a snapped vertex (a
coverage) too. Here a tile draws in an attachment-less framebuffer of the image's size with
the image's viewport, scissored to its window, so every fragment is the image's fragment;
the depth test and the G-buffer write, which need targets of the image's size in GL, are
done in the fragment shader on images of the tile's size (geometry_tile.frag.glsl).
"""

from __future__ import annotations

import moderngl
import numpy as np

from mfpipe.contract import Plan
from mfpipe.errors import BackendUnavailable
from mfpipe_moderngl.context import Session
from mfpipe_moderngl.members import uniform

STAGES = 3
"""Draws per frame: the nearest depth, the first primitive at it, its write."""


class TileRaster:
    """The depth and winner images of a tile's targets and the framebuffer of its image."""

    def __init__(self, session: Session, size: tuple[int, int]) -> None:
        res = session.res
        self.ctx = res.ctx
        self.program = res.program("geometry.vert.glsl", "geometry_tile.frag.glsl")
        self.vao = res.vertex_array(self.program, [(session.vertices, "3f", "in_position")])
        self.depth_bits = res.texture(size, 1, "u4")
        self.winner = res.texture(size, 1, "u4")
        self.cleared = bytes(4 * size[0] * size[1]), b"\xff" * (4 * size[0] * size[1])
        self.res = res
        self.image: tuple[int, int] | None = None
        self.framebuffer: moderngl.Framebuffer | None = None

    def _framebuffer(self, size: tuple[int, int]) -> moderngl.Framebuffer:
        """The attachment-less framebuffer of the image's size (made again when it changes)."""
        if self.framebuffer is None or self.image != size:
            if self.framebuffer is not None:
                self.res.objects.remove(self.framebuffer)
                self.framebuffer.release()
            try:
                self.framebuffer = self.ctx.empty_framebuffer(size)
            except moderngl.Error as exc:
                raise BackendUnavailable(
                    f"moderngl: this OpenGL driver cannot draw a tile of a {size[0]}x{size[1]} "
                    f"image (an attachment-less framebuffer of its size: {exc}); choose a "
                    "smaller size (--size) or the warp backend"
                ) from None
            self.res.objects.append(self.framebuffer)
            self.image = size
        return self.framebuffer

    def draw(self, plan: Plan, position: moderngl.Texture) -> None:
        """The tile's positions (position cleared to 0 before) with the image's fragments."""
        ox, oy, width, height = plan.image
        self.depth_bits.write(self.cleared[0])
        self.winner.write(self.cleared[1])
        self._framebuffer((width, height)).use()
        self.ctx.viewport = (0, 0, width, height)
        self.ctx.enable_only(moderngl.CULL_FACE)
        self.ctx.scissor = (ox, oy, *plan.size)
        uniform(self.program, "origin").value = (ox, oy)
        self.depth_bits.bind_to_image(0, read=True, write=True)
        self.winner.bind_to_image(1, read=True, write=True)
        position.bind_to_image(2, read=False, write=True)
        for stage in range(STAGES):
            uniform(self.program, "stage").value = stage
            self.vao.render(moderngl.TRIANGLES)
            self.ctx.memory_barrier()
        self.ctx.scissor = None

    def depth(self) -> np.ndarray:
        """The window depth (H, W) of the last draw, float32, top row first (0 where empty)."""
        width, height = self.depth_bits.size
        bits = np.frombuffer(self.depth_bits.read(), np.uint32).reshape(height, width)
        return bits[::-1].view(np.float32).copy()
