"""SSAO: ambient occlusion of a world-space radius from the G-buffer, one spiral slice a frame.

The spiral of m * n samples is split so that frame i takes S_i = {s(j*n + i) : j < m}; each
sample (angle, alpha) is a cosine-distributed hemisphere direction (Malley's method, see
mfpipe.conventions.ssao_directions) marched to the radius against the depth buffer, so the
converged ao is the share of open directions that ray-traced ambient occlusion of the same
radius measures, up to what screen space cannot see. The ssao pass reads the G-buffer, shading
reads ao.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from mfpipe.contract import FrameSamples, Pass, PreparedScene, Stream, Term, Uniform
from mfpipe.conventions import ssao_uniforms
from mfpipe.effects.base import Context, Contribution, Control, EffectRule, Sweep
from mfpipe.scale import SSAO_BIAS_SHARE, SSAO_RADIUS_SHARE, scene_scale
from mfpipe_kernels import spiral_kernel
from mfpipe_schemas import SSAO, Pipeline

PREFIX_STREAM = 3
"""The stream of the frame shuffle for frames: auto (apart from the other effects' 0, 1, 2)."""

LEAST_VISIBLE_RADIUS = 1.0
"""Pixels: an occlusion radius under this everywhere on screen reaches hardly any neighbour."""


def radius_and_bias(effect: SSAO, scene: PreparedScene) -> tuple[float, float]:
    """The radius and bias in world units: auto radius SSAO_RADIUS_SHARE of the scene scale
    (the data's horizontal diagonal), auto bias SSAO_BIAS_SHARE of the radius; so occlusion,
    a ratio of lengths, comes out the same for the same scene at any scale."""
    radius = (
        SSAO_RADIUS_SHARE * scene_scale(scene.data_bounds)
        if effect.radius == "auto"
        else float(effect.radius)
    )
    bias = SSAO_BIAS_SHARE * radius if effect.bias == "auto" else float(effect.bias)
    return radius, bias


def prefix_order(effect: SSAO, n: int) -> np.ndarray:
    """The frame order for frames: auto, a seeded shuffle. Frame i of the interleave gets spiral
    positions j*n + i, so a prefix of k < n frames in the plain order covers only the first k/n
    of each spiral segment (a bias no estimate from the frames can see); a shuffled prefix is a
    random subset, and its even and odd frames are two random halves."""
    return np.random.default_rng((effect.kernel.seed, PREFIX_STREAM)).permutation(n)


def clamps(effect: dict) -> bool:
    """Whether SSAO samples per frame move the limit: a frame's ao is clamp(1 - intensity *
    blocked / m, 0, 1) (conventions.ssao_reference); at intensity 1 or less it is linear in the
    directions blocked, so the frames of any m, which together hold the one spiral of m n
    samples, converge to the same limit; above 1 the clamp at 0 makes their grouping count."""
    return float(effect.get("intensity", SSAO.model_fields["intensity"].default)) > 1.0


class SSAORule(EffectRule):
    schema = SSAO
    inputs = ("ssao",)
    traced_truth = "bias"  # rays see occluders off screen and hidden ones
    passes_after = (
        Pass(
            "ssao",
            ("ssao",),
            ("geometry",),
            ("ao",),
            "ambient occlusion of the frame's spiral directions",
            fill={"ao": 1.0},
        ),
    )
    reruns = ("ssao",)
    reference = "raytraced"
    sweeps = (
        Sweep("ssao_samples", (2, 4, 8, 16), ("samples_per_frame",), "m={}", moves_limit=clamps),
    )
    controls = (Control("radius", "world units", 0.1, 4.0, 0.01, scale="relative"),)

    def streams(self, effect: SSAO, ctx: Context) -> tuple[Stream, ...]:
        """ssao, the frame's m spiral samples (angle radians, alpha in (0, 1)); still: alpha 0,
        the normal's direction."""
        still = np.zeros((effect.samples_per_frame, 2))
        return (Stream("ssao", still, "spiral samples (angle, alpha) of the frame"),)

    def samples(self, effect: SSAO, ctx: Context, samples: FrameSamples) -> dict[str, np.ndarray]:
        n, m = ctx.frames, effect.samples_per_frame
        spiral = spiral_kernel(m, effect.spiral_turns, n)
        if effect.kernel.order == "sequential":  # frame i gets s(i*m + j) instead of s(j*n + i)
            spiral = spiral.transpose(1, 0, 2).reshape(-1, 2).reshape(n, m, 2)
        if effect.kernel.seed:
            spiral[..., 0] += np.random.default_rng(effect.kernel.seed).uniform(0, 2 * np.pi)
        if ctx.pipeline.frames == "auto":
            spiral = spiral[prefix_order(effect, n)]
        return {"ssao": spiral}

    def contribute(self, effect: SSAO, ctx: Context, samples: FrameSamples) -> Contribution:
        """The ssao pass's uniforms (conventions.ssao_uniforms, float32 values) and its shading
        term: ao, an ambient factor read at the pixel."""
        assert ctx.camera is not None
        radius, bias = radius_and_bias(effect, ctx.scene)
        values = ssao_uniforms(
            ctx.camera.view, ctx.camera.proj_scale, radius, bias, effect.intensity
        )
        uniforms = {
            name: Uniform("vec4" if isinstance(value, tuple) else "float", value)
            for name, value in values.items()
        }
        auto = {
            f"ssao {name}": value
            for name, value in (("radius", radius), ("bias", bias))
            if getattr(effect, name) == "auto"
        }
        term = Term(self.type, "ambient", ("ao",))
        return Contribution(passes={"ssao": uniforms}, terms=(term,), auto=auto)

    def no_op(self, effect: SSAO, pipeline: Pipeline) -> str | None:
        """ao = clamp(1 - intensity * blocked / m, 0, 1) multiplies the ambient term only, and a
        point along a direction occludes only where it rises more than bias above the tangent
        plane, which no point within the radius does when bias >= radius: each case below
        gives ao * ambient exactly as without SSAO (ao = 1, or ambient = 0). An auto bias is
        under its radius; a given bias with an auto radius is not compared here (the radius
        needs the scene)."""
        if effect.intensity == 0.0:
            return "its intensity is 0, so ao = 1 everywhere"
        if pipeline.scene.light.ambient == 0.0:
            return "the light's ambient is 0, and ao only scales the ambient term"
        bias, radius = effect.bias, effect.radius
        if bias != "auto" and radius != "auto" and bias >= radius:
            return (
                f"its bias {bias:g} >= its radius {radius:g}: no sample within "
                "the radius rises above the bias, so ao = 1 everywhere"
            )
        return None

    def traced(self, effect: SSAO, ctx: Context) -> dict[str, Any]:
        """Ambient occlusion by rays with its radius, bias (auto ones resolved as above) and
        intensity: the share of cosine-weighted directions blocked within the radius."""
        radius, bias = radius_and_bias(effect, ctx.scene)
        return {"occlusion": (radius, bias, effect.intensity)}

    def below_output(self, effect: SSAO, ctx: Context) -> str | None:
        """The radius on screen is radius * proj_scale / d, largest at the nearest depth."""
        assert ctx.camera is not None
        nearest, _ = ctx.view_depths()
        radius, _ = radius_and_bias(effect, ctx.scene)
        pixels = radius * ctx.camera.proj_scale / nearest
        if pixels >= LEAST_VISIBLE_RADIUS:
            return None
        return (
            f"ssao radius {radius:g} is at most {pixels:.2g} px on screen (under "
            f"{LEAST_VISIBLE_RADIUS:g} px): its samples barely leave their own pixel"
        )


RULE = SSAORule()
"""This module's rule (the registry finds it by the effect's type)."""
