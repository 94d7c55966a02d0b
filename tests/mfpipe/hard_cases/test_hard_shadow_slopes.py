"""Hard cases of shadow bias on walls at 0 to 89 degrees to a hard light, against ray casts.

A wall whose normal makes the angle a with the light changes its shadow-map depth by tan(a)
per unit across the map, so a fixed bias either lets steep walls shadow themselves (acne) or
lets light through at every occluder's foot (peter-panning). The bias follows each pixel's
slope (mfpipe.effects.soft_shadows.shadow_bias); here the user's constant is 0, so that term
alone must keep the walls clean. The scene: a long box whose +x face is the receiver, a box
standing against that face and one in front of it. Three light families reach each angle a on
the +x faces: "high", a sun at elevation a over +x (a city at noon: roofs flat to the light,
walls steep; the walls' depth slope runs along the map's y axis), "grazing", a sun 10 degrees
over the horizon swung round until it meets the +x faces at a (0: a horizontal light; the
slope runs nearly along the map's x axis), and "diagonal", a sun whose azimuth and elevation
put the slope on the map's diagonal, where a lookup lands furthest (sqrt(2) / 2 texel) from
the stored texel centre. Truth is exact float64 visibility: each pixel centre's
ray meets the boxes or the ground at P, and P is lit unless the ray from P towards the light
hits a box. Light intensity 1, ambient 0: a lit pixel is albedo * n.l, a shadowed one 0.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mfpipe
from tests.helpers import box_occluded, boxes_pipeline, first_box_hits, pixel_rays

SIZE = (256, 192)
BOXES = [
    {"x": -1.0, "y": -2.0, "width": 1.0, "depth": 4.0, "height": 2.0},
    {"x": 0.0, "y": 0.5, "width": 0.4, "depth": 0.4, "height": 1.2},
    {"x": 1.5, "y": -1.5, "width": 0.4, "depth": 0.4, "height": 1.5},
]
GRAZING_ELEVATION = 10.0
"""Degrees: the grazing family's sun."""
ANGLES = (0.0, 30.0, 60.0, 80.0, 89.0)
"""Degrees between the +x walls' normal and the light."""
MAP_SIZES = (1024, 4096)
ACNE_BOUND = 0.005
"""Share of truly lit pixels (walls; ground and roofs) that may come out shadowed.

Measured with the slope term (both backends alike): at most 0.10 % on the walls and 0.13 % on
ground and roofs in every case here (pixel edges where two faces meet). The bias before it
(0.75 texel x cot(elevation), sized for flat ground) shadowed 21 to 54 % of the walls at 60, 80
and 89 degrees under a high sun, 10 to 55 % on the diagonal ones and 32 to 41 % at 89 degrees
under the grazing sun; 0.5 texel x tan instead of 0.75 leaves 3.0 to 4.1 % on the diagonal
walls at 60 and 80 degrees.
"""
LEAK_BOUND = 0.015
"""Share of truly shadowed pixels that may come out lit (peter-panning), walls at up to 80
degrees and the ground: measured at most 1.07 % (the old bias: up to 1.02 %, the same edges)."""
GRAZED_LEAK_BOUND = 0.05
"""The same at 89 degrees: the slope term is 43 texels of depth there, and light leaks along
the wall next to the box that stands against it: measured 3.40 % at 1024 texels and 0.29 % at
4096 (with 1 texel x tan instead of 0.75: 11.5 % at 1024)."""
MIN_SHADOWED = 100
"""Truly shadowed pixels a receiver set needs before its leak share is asserted."""


def light(angle: float, family: str) -> list[float]:
    """Unit direction to the light that meets the +x walls at angle (degrees)."""
    if family == "high":
        elevation, azimuth = angle, 0.0
    elif family == "diagonal":  # tan(azimuth) = sin(elevation): equal slope along x and y
        sin_a = math.sin(math.radians(angle))
        elevation = math.degrees(math.asin(sin_a / math.sqrt(2.0 - sin_a * sin_a)))
        azimuth = math.degrees(math.atan(math.sin(math.radians(elevation))))
    else:
        elevation = min(angle, GRAZING_ELEVATION)
        ratio = math.cos(math.radians(angle)) / math.cos(math.radians(elevation))
        azimuth = math.degrees(math.acos(min(ratio, 1.0)))
    e, a = math.radians(elevation), math.radians(azimuth)
    return [math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)]


def slope_pipeline(angle: float, family: str, map_size: int) -> dict:
    """The three boxes on a ground, one hard-light frame, no anti-aliasing, bias 0."""
    return boxes_pipeline(
        BOXES,
        scene={
            "ground": {"margin": 0.5, "color": "#d0d0d0"},
            "camera": {"eye": [6.0, -2.0, 3.0], "target": [0.0, 0.0, 0.6], "fov": 45.0},
            "light": {
                "direction": light(angle, family),
                "angular_radius": 0.0,
                "intensity": 1.0,
                "ambient": 0.0,
            },
        },
        effects=[{"type": "soft_shadows", "map_size": map_size, "bias": 0.0}],
        output={"size": list(SIZE)},
    )


def wrong_shares(angle: float, family: str, map_size: int, backend: str) -> dict[str, tuple]:
    """Per receiver set (walls: the +x faces; flat: ground and roofs): (share of truly lit
    pixels shadowed, share of truly shadowed pixels lit, truly lit, truly shadowed)."""
    with mfpipe.Renderer(slope_pipeline(angle, family, map_size), backend=backend) as r:
        r.step(1)
        frame, albedo, normal = r.image("frame"), r.image("albedo"), r.image("normal")
        scene, plan = r.scene, r.plan
        light_dir = plan.samples["light_dir"][0].astype(np.float32)
    boxes = []
    for b in BOXES:
        lo = np.array([b["x"], b["y"], 0.0]) - scene.origin
        boxes.append((lo, lo + np.array([b["width"], b["depth"], b["height"]])))
    eye, rays = pixel_rays(plan.camera, SIZE)
    points, normals = first_box_hits(eye, rays, boxes, float(scene.positions[-1, 0, 2]))
    same_face = np.all(np.abs(normal - normals) < 1e-6, axis=-1)  # NaN (nothing hit): False
    toward = light_dir.astype(np.float64)
    facing = same_face & (normals @ toward > 0.0)
    radius = 0.5 * float(np.linalg.norm(scene.bounds[1] - scene.bounds[0]))
    truly_lit = ~box_occluded(points + 1e-7 * radius * normals, toward, boxes)
    full = (albedo * np.maximum(normal @ light_dir, 0.0)[..., None]).max(axis=-1)
    rendered_lit = frame[..., :3].max(axis=-1) > 0.5 * full
    shares = {}
    for name, part in (("walls", normals[..., 0] > 0.99), ("flat", normals[..., 2] > 0.99)):
        lit, dark = facing & part & truly_lit, facing & part & ~truly_lit
        shares[name] = (
            np.sum(lit & ~rendered_lit) / max(int(lit.sum()), 1),
            np.sum(dark & rendered_lit) / max(int(dark.sum()), 1),
            int(lit.sum()),
            int(dark.sum()),
        )
    return shares


@pytest.mark.slow
@pytest.mark.parametrize("map_size", MAP_SIZES)
@pytest.mark.parametrize("family", ["high", "grazing", "diagonal"])
@pytest.mark.parametrize("angle", ANGLES)
def test_walls_at_any_angle_neither_shadow_themselves_nor_leak(
    backend: str, angle: float, family: str, map_size: int
) -> None:
    """Walls and ground against the ray cast: under ACNE_BOUND wrongly shadowed and under
    LEAK_BOUND (GRAZED_LEAK_BOUND at 89 degrees) wrongly lit, for every angle and map size."""
    shares = wrong_shares(angle, family, map_size, backend)
    for name, (acne, leak, lit, dark) in shares.items():
        print(
            f"{family} {angle:g} deg, {map_size} texels, {name}: {100 * acne:.2f} % of {lit} "
            f"lit pixels shadowed, {100 * leak:.2f} % of {dark} shadowed pixels lit"
        )
    walls, flat = shares["walls"], shares["flat"]
    assert walls[2] > 5000, "the +x walls must be in view and lit"
    assert walls[0] < ACNE_BOUND and flat[0] < ACNE_BOUND
    leak_bound = GRAZED_LEAK_BOUND if angle > 85.0 else LEAK_BOUND
    for _, leak, _, dark in shares.values():
        if dark >= MIN_SHADOWED:
            assert leak < leak_bound
    if family == "grazing" and angle > 0.0:
        assert walls[3] >= MIN_SHADOWED, "the grazing sun must shadow part of the walls"
