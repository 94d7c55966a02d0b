"""The converged penumbra of a long wall has the analytic width of a sun disc of angular radius r.

A wall of height h, thin in x and long in y, stands on the ground; the sun is at elevation e in
the xz-plane (towards -x), so the wall's top far edge casts the shadow's edge along +x. A ground
point at distance d beyond the wall sees the edge at elevation atan(h / d): it is shadowed by a
light direction of elevation t (in the xz-plane; the y component does not matter for an edge
along y) when d < h cot t. The sun's directions span elevations e - r to e + r, so the ground
is fully shadowed for d < h cot(e + r), fully lit for d > h cot(e - r), and the penumbra is
h (cot(e - r) - cot(e + r)) wide. In between, with the sun's directions uniform over the disc
of radius tan(r) on the plane tangent to the sun's centre (the ray tracer's and the plan's
parametrisation), a direction at disc coordinate u (along the elevation) has elevation
e + atan(tan(r) u). The test renders the converged shadow and compares the distance over which
the ground's light rises from 10 % to 90 % with that of this analytic profile: halving the cone
(tan(r / 2) in place of tan(r)) halves the width and fails it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mfpipe
from tests.helpers import boxes_pipeline, ground_hits

SIZE = (160, 120)
HEIGHT = 2.0
THICKNESS = 0.4
ELEVATION, RADIUS = 40.0, 5.0
"""The sun's elevation and angular radius, degrees."""
FRAMES = 128
BAND = 1.5
"""Ground pixels within this of y = 0 (the middle of the 8-unit wall) are measured."""


def wall_pipeline() -> dict:
    """The wall under the sun disc, ambient 0 (a ground pixel is albedo * mean(l.z * s))."""
    e = math.radians(ELEVATION)
    wall = {"x": 0.0, "y": -4.0, "width": THICKNESS, "depth": 8.0, "height": HEIGHT}
    return boxes_pipeline(
        [wall],
        scene={
            "ground": {"margin": 1.0, "color": "#d0d0d0"},
            "camera": {"eye": [2.4, -3.0, 7.0], "target": [2.4, 0.0, 0.0], "fov": 40.0},
            "light": {
                "direction": [-math.cos(e), 0.0, math.sin(e)],
                "angular_radius": RADIUS,
                "intensity": 1.0,
                "ambient": 0.0,
            },
        },
        effects=[{"type": "soft_shadows", "map_size": 2048}],
        frames=FRAMES,
        accumulation={"format": "rgba32f", "rounding": "nearest", "seed": 0},
        output={"size": list(SIZE)},
    )


def analytic_width() -> float:
    """h (cot(e - r) - cot(e + r)): from the last fully shadowed point to the first lit one."""
    e, r = math.radians(ELEVATION), math.radians(RADIUS)
    return HEIGHT * (1.0 / math.tan(e - r) - 1.0 / math.tan(e + r))


def analytic_profile(distances: np.ndarray, count: int = 400) -> np.ndarray:
    """E[l.z * lit] / E[l.z] at each distance beyond the wall: the sun's disc by a count^2 grid
    of points on its tangent disc (unit disc times tan(r), directions normalised)."""
    e, spread = math.radians(ELEVATION), math.tan(math.radians(RADIUS))
    grid = (np.arange(count) + 0.5) / count * 2.0 - 1.0
    u, w = (a.ravel() for a in np.meshgrid(grid, grid))
    inside = u * u + w * w <= 1.0
    u, w = u[inside], w[inside]
    centre = np.array([-math.cos(e), 0.0, math.sin(e)])
    up = np.array([math.sin(e), 0.0, math.cos(e)])
    side = np.array([0.0, 1.0, 0.0])
    light = centre + spread * (u[:, None] * up + w[:, None] * side)
    light /= np.linalg.norm(light, axis=1, keepdims=True)
    elevation = np.arctan2(light[:, 2], -light[:, 0])
    lit = distances[:, None] >= HEIGHT / np.tan(elevation)[None, :]
    return (lit * light[:, 2]).sum(axis=1) / light[:, 2].sum()


def crossing(distances: np.ndarray, profile: np.ndarray, level: float) -> float:
    """Where a rising profile (made monotone) first reaches level, linearly interpolated."""
    return float(np.interp(level, np.maximum.accumulate(profile), distances))


def rendered_profile(backend: str) -> tuple[np.ndarray, np.ndarray]:
    """(distances beyond the wall, the converged ground light there over the fully lit value),
    ground pixels of the band binned by distance."""
    with mfpipe.Renderer(wall_pipeline(), backend=backend) as renderer:
        renderer.run()
        image = renderer.image()[..., 0].astype(np.float64)
        ground_z = float(renderer.scene.positions[-1, 0, 2])
        points = ground_hits(renderer.plan.camera, SIZE, ground_z) + renderer.scene.origin
    distance = points[..., 0] - THICKNESS
    near = (np.abs(points[..., 1]) < BAND) & (distance > 0.3) & (distance < 4.5)
    edges = np.linspace(0.3, 4.5, 85)
    which = np.digitize(distance[near], edges)
    centres = 0.5 * (edges[:-1] + edges[1:])
    means = np.array([image[near][which == k].mean() for k in range(1, len(edges))])
    return centres, means / means[-4:].mean()


def test_the_analytic_profile_spans_the_closed_form_width() -> None:
    """The quadrature profile is 0 before h cot(e + r) and 1 after h cot(e - r)."""
    e, r = math.radians(ELEVATION), math.radians(RADIUS)
    start, end = HEIGHT / math.tan(e + r), HEIGHT / math.tan(e - r)
    profile = analytic_profile(np.array([start - 0.01, start + 0.05, end - 0.05, end + 0.01]))
    assert profile[0] == 0.0 and profile[3] == 1.0
    assert 0.0 < profile[1] < 0.05 and 0.95 < profile[2] < 1.0
    assert end - start == pytest.approx(analytic_width())


@pytest.mark.slow
def test_the_converged_penumbra_has_the_analytic_width(backend: str) -> None:
    """The 10-90 % rise of the rendered shadow edge is within 10 % of the analytic one's."""
    centres, rendered = rendered_profile(backend)
    fine = np.linspace(0.3, 4.5, 2000)
    analytic = analytic_profile(fine)
    widths = [
        crossing(x, p, 0.9) - crossing(x, p, 0.1)
        for x, p in ((centres, rendered), (fine, analytic))
    ]
    print(f"{backend}: 10-90 % width {widths[0]:.3f}, analytic {widths[1]:.3f}")
    assert widths[0] == pytest.approx(widths[1], rel=0.1)
    middle = crossing(centres, rendered, 0.5)
    assert middle == pytest.approx(crossing(fine, analytic, 0.5), abs=0.05)
