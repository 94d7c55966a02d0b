"""Soft shadows: one hard shadow map per frame from a light jittered inside the light's cone.

The light direction of frame i is tilted by tan(angular_radius) times a disc-kernel point; the
shadow pass renders depth from it (orthographic, fitted to the scene's bounding sphere) and
shading tests against it. The map's projection is shifted by a sub-texel offset per frame
(map_jitter, the kernel's square form): the test compares with the depth at the texel centre,
which lands uniformly within half a texel of each point over the frames, so the converged
shadow is the exact one's coverage of a texel around the point instead of the map's fixed
staircase. A still light (zero angular radius) without map_jitter renders its map once. The
test's depth bias follows each pixel's slope to the light (shadow_bias), so walls the light
grazes do not shadow themselves.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from mfpipe import conventions as cv
from mfpipe.contract import FrameSamples, Pass, PreparedScene, Stream, Term, Uniform
from mfpipe.effects.base import (
    KERNEL_SWEEP,
    LEAST_VISIBLE_BLUR,
    Context,
    Contribution,
    Control,
    EffectRule,
    Sweep,
)
from mfpipe.scale import SHADOW_BIAS_SHARE
from mfpipe_kernels import disc_kernel, square_kernel
from mfpipe_schemas import Pipeline, SoftShadows

STREAM = 2
"""Its shuffle stream: equal kernels and seeds of different effects never correlate."""
OFFSET_STREAM = 4
"""The shuffle stream of the texel offsets (apart from the light disc's and the others')."""
LIGHT_BLOCK = 1 << 16
"""Light directions per batched look_at in light_matrices."""
SHADOW_SLOPE = 0.75
"""Texels of a receiver's own depth slope the shadow bias covers (see shadow_bias)."""
SHADOW_ROUNDING = 2.0**-16
"""Window-depth room for float32 rounding of the light transform (about 500 ulps at 0.5)."""
MAX_SLOPE_ANGLE = 89.0
"""Degrees between normal and light past which the slope term stops growing (see shadow_bias)."""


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


def texel_shifted(matrices: np.ndarray, offsets: np.ndarray, map_size: int) -> np.ndarray:
    """The light matrices with the map shifted by offsets (texels, one (x, y) per matrix): an
    orthographic clip row gains 2 o / S (q.w = 1), the map moves by o texels under the scene."""
    shifted = np.array(matrices, np.float64)
    shifted[:, :2, 3] += 2.0 * np.asarray(offsets, np.float64) / map_size
    return shifted


def shadow_bias(bias: float, map_size: int, radius: float) -> dict[str, float]:
    """The shadow test's bias, per pixel: constant + slope * min(tan(angle to the light), max).

    The light's map spans 2 * radius in depth and in width (window depth = distance / 2r), so a
    texel is 2r / S wide. A planar receiver whose normal makes the angle a with the light changes
    its map depth by tan(a) per unit across the map, and a lookup lands up to half a texel from
    the stored texel centre along each map axis (sqrt(2) / 2 texel on a diagonal slope): the
    receiver shadows itself (acne) unless the bias exceeds tan(a) * sqrt(2) / 2 / S in window
    units, whatever the scene's scale. Each pixel gets SHADOW_SLOPE = 0.75 texel of its own
    slope (a margin for the lookup's rounding at texel borders): flat ground under a high sun
    gets almost nothing, a wall the sun grazes gets tens of texels. The term stops at
    MAX_SLOPE_ANGLE = 89 degrees (tan 57.3): a steeper receiver gets under 1.75 % of the light,
    so acne there is at most that dark, while an unbounded term lets light leak along grazing
    walls (peter-panning). The user's bias (world units along the light) and SHADOW_ROUNDING
    are added as the constant. A normal offset (the lookup moved 0.75 texel along n) removes
    the acne too, but it shifts every shadow edge on a slanted receiver: it let through 1 to
    2.5 % of the shadowed wall pixels at 60 and 80 degrees where this term lets through 0.2 %
    (the scene of tests/mfpipe/hard_cases/test_hard_shadow_slopes.py, grazing sun, 1024 and 2048
    texels).
    """
    return {
        "shadow_bias": bias / (2.0 * radius) + SHADOW_ROUNDING,
        "shadow_slope_bias": SHADOW_SLOPE / map_size,
        "shadow_max_slope": math.tan(math.radians(MAX_SLOPE_ANGLE)),
    }


class SoftShadowsRule(EffectRule):
    schema = SoftShadows
    inputs = ("light",)
    passes_before = (
        Pass(
            "shadow",
            ("light",),
            (),
            ("shadow_map",),
            "depth from the light of this frame (orthographic)",
            depends=("light",),
            sized_by="soft_shadows.map_size",
        ),
    )
    reruns = ("shadow",)
    reference = "raytraced"
    sweeps = (
        KERNEL_SWEEP,
        Sweep("shadow_map", (0.25, 0.5, 1, 2), ("map_size",), moves_limit=True, relative=True),
    )
    controls = (
        Control("azimuth", "degrees", -180.0, 180.0, 1.0, light=True),
        Control("elevation", "degrees", 1.0, 89.0, 1.0, light=True),
        Control("angular_radius", "degrees", 0.0, 15.0, 0.1, stretch=1.0, light=True),
    )
    """The light's direction (azimuth from +x, elevation) and angular radius, which the
    effect's penumbrae follow."""

    def varying(self, effect: SoftShadows, pipeline: Pipeline) -> frozenset[str]:
        still = pipeline.scene.light.angular_radius == 0.0 and not effect.map_jitter
        return frozenset() if still else frozenset(self.inputs)

    def streams(self, effect: SoftShadows, ctx: Context) -> tuple[Stream, ...]:
        """light_view_proj, the light's orthographic view-projection of each frame (still:
        that of the light's own direction)."""
        base = cv.normalize(ctx.pipeline.scene.light.direction)
        still = light_matrices(base[None], ctx.scene)[0]
        return (Stream("light_view_proj", still, "world(local)-to-light-clip matrix"),)

    def samples(
        self, effect: SoftShadows, ctx: Context, samples: FrameSamples
    ) -> dict[str, np.ndarray]:
        """The light jittered inside its cone (light_dir) and its matrices, shifted by the
        frame's texel offset (map_jitter), when it varies."""
        if "light" not in ctx.varying:
            return {}
        light = ctx.pipeline.scene.light
        base = cv.normalize(light.direction)
        k = effect.kernel
        light_dir = np.repeat(base[None], ctx.frames, axis=0)
        if light.angular_radius > 0.0:
            disc = disc_kernel(k.type, ctx.frames, k.seed, k.order, STREAM)
            t1, t2 = cv.orthonormal_basis(base)
            spread = math.tan(math.radians(light.angular_radius))
            tilted = base + spread * (disc[:, :1] * t1 + disc[:, 1:] * t2)
            light_dir = tilted / np.linalg.norm(tilted, axis=1, keepdims=True)
        matrices = light_matrices(light_dir, ctx.scene)
        if effect.map_jitter:
            offsets = square_kernel(k.type, ctx.frames, k.seed, k.order, OFFSET_STREAM)
            matrices = texel_shifted(matrices, offsets, effect.map_size)
        return {"light_dir": light_dir, "light_view_proj": matrices}

    def configure(self, step: Pass, effect: SoftShadows, ctx: Context) -> Pass:
        """The shadow map of map_size texels square."""
        return dataclasses.replace(step, size=(effect.map_size, effect.map_size))

    def contribute(self, effect: SoftShadows, ctx: Context, samples: FrameSamples) -> Contribution:
        """Its shading term: the shadow test s of mfpipe.conventions, a sun factor, reading the
        shadow map and the frame's light matrix, with the bias of shadow_bias."""
        radius = ctx.scene_radius
        given = effect.bias != "auto"
        constant = float(effect.bias) if given else SHADOW_BIAS_SHARE * 2.0 * radius
        bias = shadow_bias(constant, effect.map_size, radius)
        uniforms = {name: Uniform("float", value) for name, value in bias.items()}
        term = Term(self.type, "sun", ("shadow_map",), ("light_view_proj",), uniforms)
        auto = {} if given else {"soft_shadows bias": constant}
        return Contribution(terms=(term,), auto=auto)

    def no_op(self, effect: SoftShadows, pipeline: Pipeline) -> str | None:
        """The shadow test s scales only the sun term intensity * max(n.l, 0) * s, so with
        intensity 0 neither s nor the light's jittered direction can change a pixel."""
        if pipeline.scene.light.intensity == 0.0:
            return "the light has intensity 0 (ambient only): there is no sun term to shadow"
        return None

    def traced(self, effect: SoftShadows, ctx: Context) -> dict[str, Any]:
        """Visibility of the light's disc, uniform over the disc of the light's angular
        radius."""
        spread = math.tan(math.radians(ctx.pipeline.scene.light.angular_radius))
        return {"shadows": True, "light_spread": spread}

    def below_output(self, effect: SoftShadows, ctx: Context) -> str | None:
        """A penumbra is at most 2 tan(angular radius) times the occluder-to-receiver distance
        (under the scene's diameter) wide, on screen at most that * proj_scale / nearest depth.
        A still light has no penumbra: its frames (if any) only move the map's texels."""
        if "light" not in ctx.varying or ctx.pipeline.scene.light.angular_radius == 0.0:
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
            + (
                "keeps only the map's sub-texel offsets"
                if effect.map_jitter
                else "renders one shadow map"
            )
        )


RULE = SoftShadowsRule()
"""This module's rule (the registry finds it by the effect's type)."""
