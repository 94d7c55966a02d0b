"""The SSAO pass: ambient obscurance of the frame's M spiral samples (full-screen triangle)."""

from __future__ import annotations

import moderngl
import numpy as np

from mfpipe.backends.moderngl.context import Resources
from mfpipe.backends.moderngl.raster import FACE_ROW_BITS, GeometryPass
from mfpipe.contract import Frame, Plan
from mfpipe.conventions import SSAO_EPSILON

DEGREES = np.arange(360, dtype=np.float32) * np.float32(np.pi / 180.0)
"""The 360 per-pixel rotations of conventions.ssao_rotation, in radians (float32)."""


def direction_table(samples: np.ndarray) -> np.ndarray:
    """(M, 360, 4) float32: cos and sin of angle_j + k degrees, alpha_j, 0 (as the reference)."""
    angle = samples[:, :1].astype(np.float32)
    phi = angle + DEGREES[None, :]
    table = np.zeros((len(samples), 360, 4), np.float32)
    table[..., 0] = np.cos(phi)
    table[..., 1] = np.sin(phi)
    table[..., 2] = samples[:, 1:2]
    return table


class SSAOPass:
    """ao (H x W, float32) per conventions.ssao_reference; M is compiled into the shader."""

    def __init__(
        self, res: Resources, geometry: GeometryPass, size: tuple[int, int], samples: int
    ) -> None:
        self.ctx = res.ctx
        self.geometry = geometry
        self.samples = samples
        self.program = res.program(
            "fullscreen.vert.glsl", "ssao.frag.glsl", {"M": samples, "FACE_ROW_BITS": FACE_ROW_BITS}
        )
        self.program["position_map"] = 0
        self.program["faces"] = 1
        self.program["directions"] = 2
        self.directions = res.texture((360, samples), 4, "f4")
        self.vao = res.vertex_array(self.program, [])
        self.ao = res.texture(size, 1, "f4")
        self.framebuffer = res.framebuffer([self.ao])

    def run(self, plan: Plan, frame: Frame) -> None:
        """Obscurance of every pixel from the G-buffer's positions and the face normals."""
        program = self.program
        radius = plan.ssao_radius
        program["view_z"].value = tuple(np.float32(plan.camera.view[2]).tolist())
        program["radius_scale"].value = float(np.float32(radius * plan.camera.proj_scale))
        program["radius2"].value = float(np.float32(radius * radius))
        program["epsilon2"].value = float(np.float32(SSAO_EPSILON * radius * radius))
        program["bias"].value = plan.ssao_bias
        program["intensity"].value = plan.ssao_intensity
        self.directions.write(direction_table(frame.ssao).tobytes())
        self.geometry.position.use(0)
        self.geometry.faces.use(1)
        self.directions.use(2)
        self.framebuffer.use()
        self.ctx.enable_only(moderngl.NOTHING)
        self.vao.render(moderngl.TRIANGLES, vertices=3)
