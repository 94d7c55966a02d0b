"""Converged SSAO against ray-traced ambient occlusion of the same radius, on both backends.

A block of nine buildings of three heights on open ground, lit by ambient light only with
white faces, so the image is ao itself: the mean of 64 frames' ao buffers against
mfpipe.raytrace.ambient_occlusion (the cosine-weighted share of the hemisphere blocked within
the radius). Controls, which the same bounds must reject: no SSAO at all (ao = 1), and SSAO
whose reach is half the radius the truth is traced with.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import mfpipe
from mfpipe import metrics
from mfpipe.raytrace.ambient_occlusion import ambient_occlusion
from tests.helpers import boxes_pipeline

RADIUS = 2.0
FLIP_BOUND = 0.03
"""Mean LDR-FLIP of the converged ao against the ray-traced one, as grey images."""
DY_BOUND = 0.01
"""|mean ao difference| over the covered pixels."""
BUILDINGS = [
    {"x": 4.0 * i, "y": 4.0 * j, "width": 3.0, "depth": 3.0, "height": 2.0 + 2.0 * ((i + j) % 3)}
    for i in range(3)
    for j in range(3)
]


def city(radius: float) -> dict:
    """The block at 96 x 72, ambient only, SSAO of the radius (intensity 1, 64 frames)."""
    return boxes_pipeline(
        [{**b, "color": "#ffffff"} for b in BUILDINGS],
        scene={
            "ground": {"margin": 6.0, "color": "#ffffff"},
            "light": {"intensity": 0.0, "ambient": 1.0},
            "camera": {"eye": [-9.0, -14.0, 16.0], "target": [5.5, 5.5, 1.0], "fov": 45.0},
        },
        effects=[{"type": "ssao", "radius": radius}],
        frames=64,
        output={"size": [96, 72]},
    )


def converged(pipeline: dict, backend: str) -> tuple[np.ndarray, np.ndarray]:
    """The mean of every frame's ao buffer and which pixels are covered (top row first)."""
    with warnings.catch_warnings(), mfpipe.Renderer(pipeline, backend=backend) as renderer:
        warnings.simplefilter("ignore")
        total = np.zeros(renderer.plan.size[::-1])
        for _ in range(renderer.frames):
            renderer.step(1)
            total += renderer.image("ao")
        return total / renderer.frames, renderer.image("depth") > 0.0


@pytest.fixture(scope="module")
def truth() -> np.ndarray:
    """Ray-traced ambient occlusion of RADIUS (1024 rays a pixel)."""
    return ambient_occlusion(mfpipe.load(city(RADIUS)), RADIUS)


def errors(ao: np.ndarray, truth: np.ndarray, covered: np.ndarray) -> tuple[float, float]:
    """Mean FLIP of ao against truth and their mean difference over the covered pixels."""
    grey = [np.dstack([a, a, a, np.ones_like(a)]).astype(np.float32) for a in (truth, ao)]
    return metrics.flip(*grey), float((ao - truth)[covered].mean())


@pytest.mark.warp  # the truth is ray-traced
def test_converged_ssao_is_ray_traced_ambient_occlusion(backend: str, truth: np.ndarray) -> None:
    """Mean FLIP <= FLIP_BOUND and |mean difference| <= DY_BOUND; no SSAO and SSAO of half the
    radius each miss the bounds. The estimator before its calibration (Alchemy obscurance
    with the schema's intensity 2 of then) missed them too: FLIP 0.077, mean difference
    +0.034 on both backends."""
    ao, covered = converged(city(RADIUS), backend)
    flip, dy = errors(ao, truth, covered)
    none = errors(np.ones_like(ao), truth, covered)
    half = errors(converged(city(RADIUS / 2), backend)[0], truth, covered)
    print(f"{backend}: FLIP {flip:.4f} dY {dy:+.4f}; no SSAO {none}; half radius {half}")
    assert flip <= FLIP_BOUND and abs(dy) <= DY_BOUND
    for control in (none, half):
        assert control[0] > FLIP_BOUND or abs(control[1]) > DY_BOUND
