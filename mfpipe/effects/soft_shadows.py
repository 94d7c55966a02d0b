"""Soft shadows: one hard shadow map per frame from a light jittered inside the light's cone.

The light direction of frame i is tilted by tan(angular_radius) times a disc-kernel point; the
shadow pass renders depth from it (orthographic, fitted to the scene's bounding sphere) and
shading tests against it. A light of zero angular radius renders its shadow map once.
"""

from __future__ import annotations

import math

import numpy as np

from mfpipe import conventions as cv
from mfpipe.contract import FrameSamples, Pass, PreparedScene
from mfpipe.effects.base import (
    KERNEL_SWEEP,
    LEAST_VISIBLE_BLUR,
    Context,
    EffectRule,
    Sweep,
    Uniforms,
)
from mfpipe.kernels import disc_kernel
from mfpipe.schemas import Pipeline, SoftShadows

STREAM = 2
"""Its shuffle stream: equal kernels and seeds of different effects never correlate."""
LIGHT_BLOCK = 1 << 16
"""Light directions per batched look_at in light_matrices."""
SHADOW_SLOPE = 0.75
"""Texels of a horizontal receiver's own depth slope the shadow bias must cover (see below)."""
SHADOW_ROUNDING = 2.0**-16
"""Window-depth room for float32 rounding of the light transform (about 500 ulps at 0.5)."""
MIN_RECEIVER_ELEVATION = 2.0
"""Degrees; lights lower than this give a horizontal receiver under 3.5 % of their light."""


def light_matrices(direction: np.ndarray, scene: PreparedScene) -> np.ndarray:
    """Orthographic light view-projection per direction, fitted to the scene's bounding sphere."""
    centre = scene.bounds.mean(axis=0)
    radius = max(0.5 * float(np.linalg.norm(scene.bounds[1] - scene.bounds[0])), 1e-6)
    proj = cv.orthographic(radius, radius, 0.0, 2.0 * radius)
    direction = np.asarray(direction, np.float64)
    out = np.empty((len(direction), 4, 4))
    for start in range(0, len(direction), LIGHT_BLOCK):  # blocks bound the temporaries
        d = direction[start : start + LIGHT_BLOCK]
        up = np.where(np.abs(d[:, 2:]) < 0.999, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
        out[start : start + len(d)] = proj @ cv.look_at(centre + d * radius, centre, up)
    return out


def shadow_bias(bias: float, light_dir: np.ndarray, map_size: int, radius: float) -> float:
    """Shadow depth bias in window-depth units: the given one, or what keeps flat ground lit.

    The light's map spans 2 * radius in depth and in width (window depth = distance / 2r). Its
    up axis is world z, so a horizontal surface (the ground, roofs, flat cells) changes depth
    along the map's y axis only, by cot(elevation) per unit, and a lookup lands up to half a
    texel from the texel centre the map stored: the surface shadows itself (acne) unless the
    bias exceeds cot(elevation) / (2 * map_size) in window units, whatever the scene's scale.
    SHADOW_SLOPE = 0.75 texel keeps a margin for the lookup's rounding at texel borders.
    """
    given = bias / (2.0 * radius)
    up = light_dir[:, 2]
    lit = up > math.sin(math.radians(MIN_RECEIVER_ELEVATION))
    if not np.any(lit):
        return given
    cot = float(np.max(np.hypot(light_dir[lit, 0], light_dir[lit, 1]) / up[lit]))
    return max(given, SHADOW_SLOPE * cot / map_size + SHADOW_ROUNDING)


class SoftShadowsRule(EffectRule):
    schema = SoftShadows
    streams = ("light",)
    passes_before = (
        Pass(
            "shadow",
            ("light",),
            (),
            ("shadow_map",),
            "depth from the light of this frame (orthographic)",
        ),
    )
    reruns = ("shadow",)
    sweeps = (
        KERNEL_SWEEP,
        Sweep("shadow_map", (512, 1024, 2048, 4096), ("map_size",), moves_limit=True),
    )

    def varying(self, effect: SoftShadows, pipeline: Pipeline) -> frozenset[str]:
        still = pipeline.scene.light.angular_radius == 0.0
        return frozenset() if still else frozenset(self.streams)

    def samples(
        self, effect: SoftShadows, ctx: Context, samples: FrameSamples
    ) -> dict[str, np.ndarray]:
        light = ctx.pipeline.scene.light
        light_dir = samples.light_dir
        if "light" in ctx.varying:
            base = cv.normalize(light.direction)
            k = effect.kernel
            disc = disc_kernel(k.type, ctx.frames, k.seed, k.order, STREAM)
            t1, t2 = cv.orthonormal_basis(base)
            spread = math.tan(math.radians(light.angular_radius))
            tilted = base + spread * (disc[:, :1] * t1 + disc[:, 1:] * t2)
            light_dir = tilted / np.linalg.norm(tilted, axis=1, keepdims=True)
        return {"light_dir": light_dir, "light_view_proj": light_matrices(light_dir, ctx.scene)}

    def uniforms(self, effect: SoftShadows, ctx: Context, samples: FrameSamples) -> Uniforms:
        radius = ctx.scene_radius
        bias = shadow_bias(effect.bias, samples.light_dir, effect.map_size, radius)
        notes = ()
        if bias > effect.bias / (2.0 * radius):
            notes = (
                f"soft_shadows bias {effect.bias:g} is raised to {bias * 2 * radius:.3g} "
                f"world units: with {effect.map_size} texels over this scene, lower would let "
                "flat ground shadow itself (acne)",
            )
        return Uniforms({"shadow_map_size": effect.map_size, "shadow_bias": bias}, notes=notes)

    def no_op(self, effect: SoftShadows, pipeline: Pipeline) -> str | None:
        """The shadow test s scales only the sun term intensity * max(n.l, 0) * s, so with
        intensity 0 neither s nor the light's jittered direction can change a pixel."""
        if pipeline.scene.light.intensity == 0.0:
            return "the light has intensity 0 (ambient only): there is no sun term to shadow"
        return None

    def below_output(self, effect: SoftShadows, ctx: Context) -> str | None:
        """A penumbra is at most 2 tan(angular radius) times the occluder-to-receiver distance
        (under the scene's diameter) wide, on screen at most that * proj_scale / nearest depth."""
        if "light" not in ctx.varying:
            return None
        assert ctx.camera is not None
        nearest, _ = ctx.view_depths()
        angle = math.radians(ctx.pipeline.scene.light.angular_radius)
        width = 2.0 * math.tan(angle) * 2.0 * ctx.scene_radius
        pixels = width * ctx.camera.proj_scale / nearest
        if pixels >= LEAST_VISIBLE_BLUR:
            return None
        return (
            f"soft_shadows penumbrae are at most {pixels:.2g} px wide (under "
            f"{LEAST_VISIBLE_BLUR:g} px): simulated, but hardly visible; angular_radius 0 "
            "renders one shadow map"
        )


RULE = SoftShadowsRule()
"""This module's rule (the registry finds it by the effect's type)."""
