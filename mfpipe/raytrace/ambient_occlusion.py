"""Ray-traced ambient occlusion of a radius: what calibrated screen-space occlusion aims at.

``ao(P) = 1 - (1/pi) * integral over the hemisphere over n of V_r(w) cos(w, n) dw``, with
V_r(w) = 1 where the ray from P along w meets a surface within the radius r (and the hit lies
more than bias above P's tangent plane), else 0: the cosine-weighted share of open sky within
r. It is the ray tracer's occlusion (SSAO's model), on an ambient-only white scene (light
intensity 0, ambient 1, every face white), so the image is ao itself; pixels of the background
get 1. Rays through pixel centres (no anti-aliasing), float64 set-up, float32 rays.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from mfpipe.raytrace.settings import Settings
from mfpipe.raytrace.setup import model
from mfpipe_schemas import Pipeline

AO_SAMPLES = 1024
"""Hemisphere rays a pixel by default (the estimate's standard deviation under 0.016)."""


def ambient_occlusion(
    pipeline: Pipeline, radius: float, bias: float = 0.0, ao_samples: int = AO_SAMPLES
) -> np.ndarray:
    """(H, W) float32 ambient occlusion of radius (world units) of the pipeline's visible
    surfaces, top row first; its effects are ignored but for the camera."""
    from mfpipe.prepare import prepare_scene
    from mfpipe.raytrace import trace

    plain = pipeline.model_copy(update={"effects": []})
    scene = prepare_scene(plain.scene)
    white = dataclasses.replace(scene, colors=np.ones_like(scene.colors))
    m = dataclasses.replace(
        model(plain, white),
        ambient=1.0,
        intensity=0.0,
        occlusion=(float(radius), float(bias), 1.0),
        background=np.ones(3),
    )
    settings = Settings(rays=1, light_samples=1, ao_samples=ao_samples)
    return np.ascontiguousarray(trace.trace_scene(white, m, settings).image[..., 0])
