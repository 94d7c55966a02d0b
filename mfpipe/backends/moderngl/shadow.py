"""The shadow pass: light window depth of the frame's light direction (orthographic, S x S)."""

from __future__ import annotations

import moderngl

from mfpipe.backends.moderngl.context import Resources, mat4
from mfpipe.contract import Frame


class ShadowPass:
    """A float32 depth map rasterized like the geometry pass (GREATER, culled), no offsets."""

    def __init__(self, res: Resources, vertices: moderngl.Buffer, size: int) -> None:
        self.ctx = res.ctx
        self.program = res.program("shadow.vert.glsl", "shadow.frag.glsl")
        self.vao = res.vertex_array(self.program, [(vertices, "3f", "in_position")])
        self.map = res.depth_texture((size, size))
        self.framebuffer = res.framebuffer([], self.map)

    def run(self, frame: Frame) -> None:
        """Clear the map to 0 and draw every triangle with the frame's light view-projection."""
        self.program["light_view_proj"].write(mat4(frame.light_view_proj))
        self.framebuffer.use()
        self.framebuffer.clear(depth=0.0)
        self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.ctx.depth_func = ">"
        self.vao.render(moderngl.TRIANGLES)
