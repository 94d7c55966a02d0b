"""What the ray tracer models of a pipeline: camera, lens, light, shadows and occlusion, float64.

Inputs are shared with the rasterizers (the prepared scene, the plan's camera framing and the
effects' parameters as their rules define them); everything derived from them here is the ray
tracer's own. Each effect's rule says what the effect changes in the ray tracer's model
(EffectRule.traced, mfpipe.effects); an enabled effect whose rule has no model has no
ray-traced reference.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from mfpipe import conventions as cv
from mfpipe import effects
from mfpipe.camera import camera_setup
from mfpipe.contract import CameraSetup, PreparedScene
from mfpipe.effects.base import EffectRule
from mfpipe_schemas import Pipeline


@dataclass(frozen=True)
class DistanceBlend:
    """Each hit's colour blended towards colour: rgb -> colour + f(d) * (rgb - colour), d its
    distance from the eye, f given at d = k * step (k = 0, 1, ...; linear between, the last
    value beyond): a colour term of distance such as fog, its formula the rule's."""

    colour: np.ndarray
    """Linear RGB."""
    factor: np.ndarray
    step: float


@dataclass(frozen=True)
class Model:
    """The ray tracer's view of a pipeline (local frame of the prepared scene, float64)."""

    size: tuple[int, int]
    camera: CameraSetup
    jitter: bool = False
    """Rays spread over the pixel box (anti-aliasing) instead of through its centre."""
    lens_radius: float = 0.0
    """Thin-lens radius, world units (0: pinhole)."""
    focal_distance: float = 0.0
    light_axis: np.ndarray = None  # type: ignore[assignment]
    light_spread: float = 0.0
    """tan of the light's angular radius: light directions axis + spread * (unit disc point)."""
    shadows: bool = False
    ambient: float = 0.0
    intensity: float = 0.0
    occlusion: tuple[float, float, float] | None = None
    """(radius, bias, intensity) of ambient occlusion, None without it."""
    blend: DistanceBlend | None = None
    background: np.ndarray = None  # type: ignore[assignment]


def modelled(rule: EffectRule) -> bool:
    """Whether the ray tracer has a model of the rule's effect (the rule defines traced)."""
    return type(rule).traced is not EffectRule.traced


def unmodelled(pipeline: Pipeline) -> list[str]:
    """The enabled effects of the pipeline the ray tracer has no model of."""
    return [e.type for e in pipeline.effects if e.enabled and not modelled(effects.rule_for(e))]


def model(pipeline: Pipeline, scene: PreparedScene) -> Model:
    """The ray tracer's model of the pipeline; raises ValueError for an unmodelled effect."""
    missing = unmodelled(pipeline)
    if missing:
        raise ValueError(f"the ray tracer has no model of {', '.join(missing)}")
    light = pipeline.scene.light
    camera = camera_setup(pipeline, scene)
    ctx = effects.Context(pipeline, scene, 1, frozenset(), camera)
    result = Model(
        size=pipeline.output.size,
        camera=camera,
        light_axis=cv.normalize(light.direction),
        ambient=light.ambient,
        intensity=light.intensity,
        background=np.asarray(scene.background, np.float64),
    )
    for effect in pipeline.effects:
        if effect.enabled:
            result = replace(result, **effects.rule_for(effect).traced(effect, ctx))
    return result
