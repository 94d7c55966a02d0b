"""SSAO: Alchemy ambient obscurance with the paper's interleaved spiral, one slice per frame.

The spiral of m * n samples is split so that frame i takes S_i = {s(j*n + i) : j < m} (every
frame gets near, middle and far samples); the ssao pass reads the G-buffer, shading reads ao.
"""

from __future__ import annotations

import numpy as np

from mfpipe.contract import FrameSamples, Pass
from mfpipe.effects.base import Context, EffectRule, Sweep, Uniforms
from mfpipe.kernels import spiral_kernel
from mfpipe.schemas import SSAO


class SSAORule(EffectRule):
    schema = SSAO
    streams = ("ssao",)
    passes_after = (
        Pass(
            "ssao",
            ("ssao",),
            ("geometry",),
            ("ao",),
            "ambient obscurance with the frame's spiral slice",
        ),
    )
    reruns = ("ssao",)
    reference = "raytraced"
    sweeps = (
        Sweep("ssao_samples", (2, 4, 8, 16), ("samples_per_frame",), "m={}", moves_limit=True),
    )

    def samples(self, effect: SSAO, ctx: Context, samples: FrameSamples) -> dict[str, np.ndarray]:
        n, m = ctx.frames, effect.samples_per_frame
        spiral = spiral_kernel(m, effect.spiral_turns, n)
        if effect.kernel.order == "sequential":  # frame i gets s(i*m + j) instead of s(j*n + i)
            spiral = spiral.transpose(1, 0, 2).reshape(-1, 2).reshape(n, m, 2)
        if effect.kernel.seed:
            spiral[..., 0] += np.random.default_rng(effect.kernel.seed).uniform(0, 2 * np.pi)
        return {"ssao": spiral}

    def uniforms(self, effect: SSAO, ctx: Context, samples: FrameSamples) -> Uniforms:
        fields = {
            "ssao_radius": effect.radius,
            "ssao_bias": effect.bias,
            "ssao_intensity": effect.intensity,
        }
        return Uniforms(fields)


RULE = SSAORule()
"""This module's rule (the registry finds it by the effect's type)."""
