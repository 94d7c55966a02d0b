"""Properties both backends share, which their agreement cannot check: SSAO's reach is exactly
its radius, and the soft-shadow light fills a cone of exactly the light's angular radius.

SSAO (mfpipe.conventions.ssao_reference): the points of a direction lie within the radius of
pixel C, and one occludes only where the surface in front of it lies less than the radius
before it and more than bias above C's tangent plane. A wall stands on the ground and the
camera sees the ground in front of it: for a ground point farther than the radius from the
wall on the camera's side of it every point shows the ground or the wall behind it, so its ao
is exactly 1 in every frame; a surface in view reaches no farther than the radius plus the
radius along the view ray before a point (at most 1.3 radius at this camera's corners), so any
ground point over 2.5 radius from the wall gets exactly 1 too (behind the wall's ends, the
space the wall hides counts as solid for the radius); ground points between 0.2 and 0.8
radius from the wall reach it with some direction over the frames (ao < 1), which a reach
short of the world radius (half of it) no longer does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mfpipe
from mfpipe import conventions as cv
from mfpipe.srgb import srgb_to_linear
from tests.helpers import boxes_pipeline, ground_hits
from tests.mfpipe.test_plan import plan_of

SIZE = (96, 72)
GROUND = "#d0d0d0"
WALL = {"x": -2.0, "y": 0.0, "width": 4.0, "depth": 0.5, "height": 3.0, "color": "#808080"}
RADIUS = 1.0


def wall_distance(points: np.ndarray) -> np.ndarray:
    """Distance in the ground plane from each local point to the wall's footprint."""
    lo = np.array([WALL["x"], WALL["y"]])
    hi = lo + np.array([WALL["width"], WALL["depth"]])
    gap = np.maximum(np.maximum(lo - points[..., :2], points[..., :2] - hi), 0.0)
    return np.linalg.norm(gap, axis=-1)


def ssao_frames(backend: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every frame's ao, which pixels show the ground, and their local points."""
    pipeline = boxes_pipeline(
        [WALL],
        scene={
            "ground": {"margin": 4.0, "color": GROUND},
            "camera": {"eye": [0.5, -6.0, 4.0], "target": [0.0, 0.0, 0.5], "fov": 50.0},
        },
        effects=[{"type": "ssao", "radius": RADIUS, "bias": 1e-3, "intensity": 1.0}],
        frames=32,
        output={"size": list(SIZE)},
    )
    albedo = np.float32(srgb_to_linear(tuple(int(GROUND[k : k + 2], 16) / 255 for k in (1, 3, 5))))
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        origin = renderer.scene.origin
        ground_z = float(renderer.scene.positions[-1, 0, 2])
        points = ground_hits(renderer.plan.camera, SIZE, ground_z) + origin
        frames = []
        for _ in range(renderer.frames):
            renderer.step(1)
            frames.append(renderer.image("ao"))
        ground = renderer.image("albedo")[..., 0] == albedo[0]
    return np.array(frames), ground, points


def test_ssao_is_exactly_one_beyond_its_radius_and_below_one_inside(backend: str) -> None:
    """Ground pixels on the camera's side of the wall over 1.02 radius from it, and any over
    2.5 radius: ao == 1 in all 32 frames; those within 0.2 to 0.8 radius: converged ao < 1 at
    90 % of them or more."""
    ao, ground, points = ssao_frames(backend)
    distance = wall_distance(points)
    front = points[..., 1] < WALL["y"]
    beyond = ground & (distance > 1.02 * RADIUS) & front
    far = ground & (distance > 2.5 * RADIUS)
    inside = ground & (distance > 0.2 * RADIUS) & (distance < 0.8 * RADIUS)
    mean = ao.mean(axis=0)
    share = float(np.mean(mean[inside] < 1.0))
    print(
        f"{beyond.sum()} pixels beyond in front, {far.sum()} far, {inside.sum()} inside, "
        f"{share:.3f} of those occluded"
    )
    assert beyond.sum() > 500 and far.sum() > 500 and inside.sum() > 50
    assert np.all(ao[:, beyond] == 1.0) and np.all(ao[:, far] == 1.0)
    assert share >= 0.9


@pytest.mark.parametrize("degrees", [0.5, 4.0, 15.0])
def test_light_samples_fill_a_cone_of_exactly_the_angular_radius(degrees: float) -> None:
    """Angles between the frames' light directions and the light's axis: none over the
    angular radius, the largest within 3 % of it (256 frames), and their mean direction the
    axis (within 2 % of the radius)."""
    direction = [-0.5, -0.8, 1.0]
    plan = plan_of(
        [{"type": "soft_shadows"}],
        frames=256,
        scene={"light": {"direction": direction, "angular_radius": degrees}},
    )
    axis = np.array(direction) / np.linalg.norm(direction)
    lights = plan.samples["light_dir"]
    angles = np.degrees(np.arccos(np.clip(lights @ axis, -1.0, 1.0)))
    mean = lights.mean(axis=0)
    off_axis = math.degrees(math.acos(min(float(mean @ axis) / np.linalg.norm(mean), 1.0)))
    print(f"{degrees} deg: largest {angles.max():.4f}, mean direction off by {off_axis:.4f}")
    assert angles.max() <= degrees * (1 + 1e-9)
    assert angles.max() >= 0.97 * degrees
    assert off_axis <= 0.02 * degrees


def test_each_backends_ao_is_the_reference_on_its_own_g_buffer(backend: str) -> None:
    """Every frame's ao buffer against conventions.ssao_reference on the same frame's
    G-buffer (positions, normals, coverage) and spiral samples, with the values
    conventions.ssao_uniforms gives the camera, radius, auto bias (1 % of it) and intensity:
    equal within 1e-5 at 99.5 % of the pixels or more (a view depth an ulp apart can move a
    point by a pixel), and the frames' means within 1e-3."""
    pipeline = boxes_pipeline(
        [WALL, {**WALL, "x": -1.0, "y": -1.5, "width": 1.0, "height": 1.0}],
        scene={"ground": {"margin": 2.0}, "camera": {"eye": [0.5, -6.0, 4.0], "fov": 50.0}},
        effects=[{"type": "ssao", "radius": RADIUS, "intensity": 1.0, "samples_per_frame": 6}],
        frames=4,
        output={"size": list(SIZE)},
    )
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        plan = renderer.plan
        uniforms = cv.ssao_uniforms(plan.camera.view, plan.camera.proj_scale, RADIUS, 0.01, 1.0)
        for i in range(plan.frames):
            renderer.step(1)
            position = renderer.image("position")[::-1].astype(np.float32)
            normal = renderer.image("normal")[::-1].astype(np.float32)
            covered = renderer.image("depth")[::-1] > 0.0
            expected = cv.ssao_reference(
                position, normal, covered, plan.samples["ssao"][i], uniforms
            )[::-1]
            got = renderer.image("ao")
            apart = float(np.mean(np.abs(got - expected) > 1e-5))
            print(
                f"frame {i}: {apart:.4f} of pixels apart, mean {got.mean():.5f} vs "
                f"{expected.mean():.5f}, obscured {np.mean(expected < 1):.3f}"
            )
            assert np.mean(expected < 1.0) > 0.05
            assert apart <= 0.005
            assert abs(float(got.mean() - expected.mean())) <= 1e-3
