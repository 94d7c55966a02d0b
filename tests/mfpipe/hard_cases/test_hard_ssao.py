"""Hard cases of SSAO: radii far under a pixel and far over the scene, depth discontinuities.

The occlusion of mfpipe.conventions.ssao_reference: direction j's points X_k within the radius
r of C are occluded where the surface Q their pixel shows lies in front of X_k by less than r
and more than bias above C's tangent plane, and ao = clamp(1 - intensity blocked / m, 0, 1).
Each test names the exact value the formula must give in its limit, so any NaN, clamp of NaN
or stray sample shows.
"""

from __future__ import annotations

import numpy as np
import pytest

import mfpipe
from tests.helpers import SUBPIXEL, boxes_pipeline, ground_hits, warns_if

SIZE = (64, 48)
FRAMES = 4
SCENE = [
    {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1},
    {"x": 1.5, "y": 0.2, "width": 1, "depth": 1.5, "height": 0.3},
]


def ao_frames(pipeline: dict, backend: str) -> np.ndarray:
    """(frames, H, W) ao buffers of every IF."""
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        frames = []
        for _ in range(renderer.frames):
            renderer.step(1)
            frames.append(renderer.image("ao"))
    return np.array(frames)


@pytest.mark.parametrize("radius", [1e-30, 1e-12, 1e-3, 1.0, 1e3, 1e20])
def test_ao_stays_in_the_unit_range_and_exact_in_its_limits(backend: str, radius: float) -> None:
    """min and max of ao over 4 IFs, bias 0, for radii from 1e-30 to 1e20 (scene: 2.5 units).

    Under half a pixel every point lands on the pixel itself, Q = C and (Q - C).n = 0 is not
    above the bias: ao is exactly 1 (at r = 1e-30 the points are C itself in float32). Far
    over the scene (r >= 1e3: the nearest point r / 8 from C, 50 scenes away) every point
    lands on the background or off screen, or behind the eye, and ao is exactly 1 again, with
    no NaN from the projections of points 1e19 away (r = 1e20). In between (r = 1), ao spans
    (0, 1].
    """
    pipeline = boxes_pipeline(
        SCENE,
        scene={"ground": {"margin": 1.0}},
        effects=[{"type": "ssao", "radius": radius, "bias": 0.0}],
        frames=FRAMES,
        output={"size": list(SIZE)},
    )
    with warns_if(radius <= 1e-3, SUBPIXEL):
        ao = ao_frames(pipeline, backend)
    assert np.all(np.isfinite(ao))
    assert ao.min() >= 0.0 and ao.max() <= 1.0
    print(f"radius {radius:g}: ao in [{ao.min():.4f}, {ao.max():.4f}]")
    if radius <= 1e-3 or radius >= 1e3:
        assert np.all(ao == 1.0)
    else:
        assert ao.min() < 0.9 and ao.max() == 1.0


@pytest.mark.parametrize("radius", [1e-3, 1.0, 30.0, 1e6])
def test_open_flat_ground_is_unoccluded_at_every_radius(backend: str, radius: float) -> None:
    """ao of a scene that is one plane (3 x 3 flat cells at z = 0, no ground), bias 0: all 1.

    Every sample lies on the plane, so v.n is the rounding of interpolated heights: exactly 0
    here (every vertex has local z = 0, so z / w interpolates to 0), and v.n - bias = 0 gives
    o_j = 0 for any radius, from a thousandth of a cell to a million scenes.
    """
    cells = [
        {"x": i, "y": j, "width": 1, "depth": 1, "height": 0, "color": "#a0a0a0"}
        for i in range(3)
        for j in range(3)
    ]
    pipeline = boxes_pipeline(
        cells,
        scene={"ground": None},
        effects=[{"type": "ssao", "radius": radius, "bias": 0.0}],
        frames=FRAMES,
        output={"size": list(SIZE)},
    )
    with warns_if(radius <= 1e-3, SUBPIXEL):
        ao = ao_frames(pipeline, backend)
    assert np.all(ao == 1.0)


POSTS = [
    {"x": -0.6 + 1.5 * k, "y": 2.0 + 6.0 * k, "width": 0.3, "depth": 0.3, "height": 1.2 + 0.6 * k}
    for k in range(5)
]
"""Posts from 3 to 30 units from the eye, in front of ground running to 60 units."""
LOW = {"eye": [0.0, -1.0, 1.5], "target": [1.0, 12.0, 0.4], "fov": 50.0}
REACH = 2.5
"""Radii: a surface in view occludes a point within the radius when it lies less than the
radius before it, so it reaches the radius plus up to 1.3 radii along the view ray at this
camera's corners, plus the rounding to a pixel."""


@pytest.mark.parametrize(
    "planes", [{}, {"near": 1e-4, "far": 100.0}], ids=["fitted", "far-near-1e6"]
)
def test_ssao_draws_no_halo_across_depth_discontinuities(backend: str, planes: dict) -> None:
    """ao of ground pixels that are farther than REACH radii from every post, in 4 IFs: all 1.

    Screen-space AO samples across silhouettes: a point above a ground pixel beside a post's
    outline lands on the post, which is close on screen but far in depth. The range check
    (the surface in front of a point counts only within the radius before it) must keep those
    out, or the posts get dark halos on the ground behind them. With r = 0.3 and posts 3 to 30
    units away the radius spans 0.4 to 4 pixels at the far end and up to 10 pixels near the
    eye. A ground pixel's world point (float64 ray cast through its centre) farther than REACH
    radii from every post's box has no surface in view within the estimator's reach: ground
    points lie below the bias, post surfaces farther in depth than the radius. Checked with
    fitted clip planes and with far / near = 1e6 (SSAO reads world positions, not depth: the
    same answer).
    """
    pipeline = boxes_pipeline(
        POSTS,
        scene={"ground": {"margin": 3.0, "color": "#00ff00"}, "camera": {**LOW, **planes}},
        effects=[{"type": "ssao", "radius": 0.3}],
        frames=FRAMES,
        output={"size": list(SIZE)},
    )
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        ground = np.zeros(SIZE[::-1], bool)
        ao = []
        for _ in range(renderer.frames):
            renderer.step(1)
            ao.append(renderer.image("ao"))
            ground = renderer.image("albedo")[..., 1] > 0.5
        camera, origin = renderer.plan.camera, renderer.scene.origin
        ground_z = float(renderer.scene.positions[-1, 0, 2])
    point = ground_hits(camera, SIZE, ground_z)
    distance = np.full(SIZE[::-1], np.inf)
    for post in POSTS:
        lo = np.array([post["x"], post["y"], 0.0]) - origin
        hi = lo + np.array([post["width"], post["depth"], post["height"]])
        gap = np.maximum(np.maximum(lo - point, point - hi), 0.0)
        distance = np.minimum(distance, np.linalg.norm(gap, axis=-1))
    open_ground = ground & (distance > 0.3 * REACH)
    beside = np.zeros_like(open_ground)
    beside[:, 1:] |= ~ground[:, :-1]
    beside[:, :-1] |= ~ground[:, 1:]
    ao = np.array(ao)
    halo = int(np.sum(ao[:, open_ground] < 1.0))
    print(
        f"{planes or 'fitted'}: {int(open_ground.sum())} open ground pixels, "
        f"{int((open_ground & beside).sum())} beside a silhouette; {halo} darkened"
    )
    assert (open_ground & beside).sum() >= 10, "the check must reach silhouettes"
    assert ao.min() < 0.95, "the posts occlude the ground near their feet"
    assert halo == 0
