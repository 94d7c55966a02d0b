"""The accumulate pass: acc += (IF - acc) * weight into ping-pong targets of the plan's format.

rgba32f targets have a second rgba32f attachment, the compensated sum's rounding residual."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import moderngl
import numpy as np

from mfpipe.backends.moderngl.context import Session, read_texture
from mfpipe.contract import Plan, PreparedScene

FORMATS = {"rgba8": ("f1", 8), "rgba16f": ("f2", 16), "rgba32f": ("f4", 32)}
"""Accumulation format -> (moderngl dtype, the shader's FORMAT)."""
TARGET_BYTES = {"rgba32f": 16, "rgba16f": 8, "rgba8": 4}
"""Bytes per pixel of one accumulation target."""


class AccumulatePass:
    """Reads the previous target and the IF, writes the other target, then swaps (no blending)."""

    readable: ClassVar[frozenset[str]] = frozenset({"accumulated"})
    pass_name: ClassVar[str] = "accumulate"

    @staticmethod
    def memory(scene: PreparedScene, plan: Plan) -> int:
        """Bytes of the two targets (and the two rgba32f residuals of the compensated sum)."""
        return plan.size[0] * plan.size[1] * (2 * TARGET_BYTES[plan.accumulation_format]
                                        + (2 * 16 if plan.accumulation_format == "rgba32f" else 0))

    def __init__(self, session: Session, scene: PreparedScene, plan: Plan,
                 passes: Mapping[str, Any]) -> None:
        res, size, fmt = session.res, plan.size, plan.accumulation_format
        self.ctx = res.ctx
        self.shade = passes["shade"]
        dtype, bits = FORMATS[fmt]
        self.stochastic = plan.rounding == "stochastic"
        defines = {"FORMAT": bits, "STOCHASTIC": int(self.stochastic)}
        self.program = res.program("fullscreen.vert.glsl", "accumulate.frag.glsl", defines)
        self.program["frame_map"] = 0
        self.program["acc_map"] = 1
        self.compensated = fmt == "rgba32f"
        if self.compensated:
            self.program["residual_map"] = 2
        self.vao = res.vertex_array(self.program, [])
        self.targets = [res.texture(size, 4, dtype) for _ in range(2)]
        self.residuals = [res.texture(size, 4, "f4") for _ in range(2)] if self.compensated else []
        self.framebuffers = [
            res.framebuffer([t, *self.residuals[k : k + 1]]) for k, t in enumerate(self.targets)
        ]
        for framebuffer in self.framebuffers:
            framebuffer.clear(0.0, 0.0, 0.0, 0.0)
        self.current = 0

    @property
    def result(self) -> moderngl.Texture:
        """The target holding the multi-frame so far."""
        return self.targets[self.current]

    def accumulate(self, weight: float, noise_base: int) -> None:
        """Blend the last IF into the multi-frame with the given weight (stochastic rounding
        hashes with noise_base, conventions.noise_base of the frame)."""
        program = self.program
        program["weight"].value = weight
        if self.stochastic:
            program["noise_base"].value = noise_base
        self.shade.frame.use(0)
        self.result.use(1)
        if self.compensated:
            self.residuals[self.current].use(2)
        self.current = 1 - self.current
        self.framebuffers[self.current].use()
        self.ctx.enable_only(moderngl.NOTHING)
        self.vao.render(moderngl.TRIANGLES, vertices=3)

    def read(self, what: str) -> np.ndarray:
        """The multi-frame (H, W, 4) as float32, top row first."""
        return read_texture(self.result)
