"""The SSAO pass: ambient occlusion of the frame's M spiral directions (full-screen triangle)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import moderngl
import numpy as np

from mfpipe.contract import Frame, Plan, PreparedScene
from mfpipe.conventions import SSAO_STEPS, ssao_directions
from mfpipe_moderngl.context import Session, read_texture
from mfpipe_moderngl.members import uniform
from mfpipe_moderngl.raster import FACE_ROW_BITS
from mfpipe_moderngl.uniforms import set_uniforms


def direction_table(samples: np.ndarray) -> np.ndarray:
    """(M, 360, 4) float32: conventions.ssao_directions' (a, b, c) of sample j at k degrees, 0."""
    table = np.zeros((len(samples), 360, 4), np.float32)
    table[..., :3] = ssao_directions(samples)
    return table


class SSAOPass:
    """ao (H x W, float32) per conventions.ssao_reference; M is compiled into the shader."""

    readable: ClassVar[frozenset[str]] = frozenset({"ao"})
    pass_name: ClassVar[str] = "ssao"

    @staticmethod
    def memory(scene: PreparedScene, plan: Plan) -> int:
        """Bytes of the float32 AO target."""
        return plan.size[0] * plan.size[1] * 4

    def __init__(self, session: Session, scene: PreparedScene, plan: Plan,
                 passes: Mapping[str, Any]) -> None:
        res, size, samples = session.res, plan.size, plan.samples["ssao"].shape[1]
        self.ctx = res.ctx
        self.geometry = passes["geometry"]
        self.samples = samples
        self.program = res.program(
            "fullscreen.vert.glsl",
            "ssao.frag.glsl",
            {"M": samples, "STEPS": SSAO_STEPS, "FACE_ROW_BITS": FACE_ROW_BITS},
        )
        self.program["position_map"] = 0
        self.program["faces"] = 1
        self.program["directions"] = 2
        self.directions = res.texture((360, samples), 4, "f4")
        self.vao = res.vertex_array(self.program, [])
        self.ao = res.texture(size, 1, "f4")
        self.buffers = {"ao": self.ao}
        """The textures of its writes that other passes read, by buffer name."""
        self.framebuffer = res.framebuffer([self.ao])

    def run(self, plan: Plan, frame: Frame) -> None:
        """Occlusion of every pixel from the G-buffer's positions and the face normals."""
        set_uniforms(self.program, plan.uniforms[self.pass_name])
        ox, oy, width, height = plan.image
        uniform(self.program, "origin").value = (ox, oy)
        uniform(self.program, "image_size").value = (width, height)
        self.directions.write(direction_table(frame["ssao"]).tobytes())
        self.geometry.position.use(0)
        self.geometry.faces.use(1)
        self.directions.use(2)
        self.framebuffer.use()
        self.ctx.enable_only(moderngl.NOTHING)
        self.vao.render(moderngl.TRIANGLES, vertices=3)

    def read(self, what: str) -> np.ndarray:
        """The occlusion (H, W), top row first."""
        return read_texture(self.ao)[..., 0]
