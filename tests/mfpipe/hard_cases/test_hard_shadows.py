"""Hard cases of shadows: angular radius 0, tiny and tens of degrees; acne and peter-panning.

Shadow test of mfpipe.conventions: a point P is lit unless the light's map holds a depth more
than its bias (window units, distance / scene diameter) in front of it, the plan's constant
plus its slope term for P's normal. Its float64 twin: P is lit unless the ray from
P + bias_world l towards the light l hits an occluder, which is the analytic shadow with its
peter-panning (light leaks only where the occluder is within the bias of P). Map texels blur
that boundary by about a texel; ground pixels within 1.5 texels of it in some frame are left
out of the comparisons. Light intensity 1, ambient 0: a ground IF pixel
is albedo * max(n.l_i, 0) * s_i, so s_i can be read back exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import mfpipe
from mfpipe.effects import soft_shadows as planner
from mfpipe.srgb import srgb_to_linear
from tests.helpers import (
    box_occluded,
    boxes_pipeline,
    ground_hits,
    shading_uniform,
    warns_if,
)

SIZE = (96, 72)
GROUND = "#d0d0d0"
BOX = {"x": 0.0, "y": 0.0, "width": 0.6, "depth": 0.6, "height": 2.0}
CAMERA = {"eye": [4.0, -5.0, 6.0], "target": [1.6, 0.8, 0.0], "fov": 45.0}


def light_direction(elevation: float, azimuth: float = 200.0) -> list[float]:
    """Unit direction towards a light at elevation and azimuth (degrees, from +x)."""
    e, a = math.radians(elevation), math.radians(azimuth)
    return [math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), math.sin(e)]


def shadow_pipeline(
    angular_radius: float,
    scale: float = 1.0,
    elevation: float = 40.0,
    boxes: list | None = None,
    bias: float = 0.05,
) -> dict:
    """The scene with every length times scale; soft shadows at 1024 texels, 8 frames."""
    boxes = [BOX] if boxes is None else boxes
    return boxes_pipeline(
        [{k: v * scale if k != "color" else v for k, v in b.items()} for b in boxes],
        scene={
            "ground": {"margin": 6.0, "color": GROUND},
            "camera": {
                **CAMERA,
                "eye": [c * scale for c in CAMERA["eye"]],
                "target": [c * scale for c in CAMERA["target"]],
            },
            "light": {
                "direction": light_direction(elevation),
                "angular_radius": angular_radius,
                "intensity": 1.0,
                "ambient": 0.0,
            },
        },
        effects=[{"type": "soft_shadows", "map_size": 1024, "bias": bias}],
        frames=8,
        output={"size": list(SIZE)},
    )


def ground_points(renderer: mfpipe.Renderer) -> np.ndarray:
    """(H, W, 3) local points where the pixel centres' rays meet the ground, top row first."""
    ground_z = float(renderer.scene.positions[-1, 0, 2])
    return ground_hits(renderer.plan.camera, SIZE, ground_z)


def shadow_frames(pipeline: dict, backend: str) -> dict[str, np.ndarray]:
    """Per IF: the read-back s on ground pixels, the analytic s and which pixels are clear."""
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        plan, scene = renderer.plan, renderer.scene
        points = ground_points(renderer)
        lights = plan.samples["light_dir"].astype(np.float32).astype(np.float64)
        radius = 0.5 * float(np.linalg.norm(scene.bounds[1] - scene.bounds[0]))
        texel = 2 * radius / plan.step("shadow").size[0]
        boxes = []
        for b in pipeline["scene"]["layers"][0]["boxes"]:
            lo = np.array([b["x"], b["y"], b.get("z", 0.0)]) - scene.origin
            boxes.append((lo, lo + np.array([b["width"], b["depth"], b["height"]])))
        constant, slope_bias, max_slope = (
            shading_uniform(plan, f"shadow_{name}") for name in ("bias", "slope_bias", "max_slope")
        )
        rendered, expected, clear = [], [], []
        albedo = np.float32(
            srgb_to_linear(tuple(int(GROUND[k : k + 2], 16) / 255 for k in (1, 3, 5)))
        )[0]
        for i in range(plan.frames):
            renderer.step(1)
            frame = renderer.image("frame")[..., 0]
            ground = renderer.image("albedo")[..., 0] == albedo
            light = lights[i]
            slope = min(math.sqrt(1.0 - light[2] ** 2) / light[2], max_slope)
            bias = (constant + slope_bias * slope) * 2 * radius
            lit = albedo * np.float32(light[2])
            rendered.append(np.where(ground, frame > 0.5 * lit, True))
            start = points + bias * light
            analytic = ~box_occluded(start, light, boxes)
            reach = 1.5 * texel / max(light[2], 1e-6)
            moved = [
                ~box_occluded(start + np.array([dx, dy, 0.0]), light, boxes)
                for dx, dy in ((reach, 0), (-reach, 0), (0, reach), (0, -reach))
            ]
            clear.append(ground & np.all([m == analytic for m in moved], axis=0))
            expected.append(analytic)
    return {
        "rendered": np.array(rendered),
        "expected": np.array(expected),
        "clear": np.array(clear),
        "bias": np.array(bias),
        "texel": np.array(texel),
    }


CASES = {
    "hard": (0.0, 1.0, 40.0),
    "hard-km-scene": (0.0, 1e3, 40.0),
    "tiny-0.01deg": (0.01, 1.0, 40.0),
    "large-30deg": (30.0, 1.0, 55.0),
    "largest-45deg": (45.0, 1.0, 60.0),
}
"""(angular radius in degrees, scale of every length, light elevation in degrees)."""


@pytest.mark.parametrize("case", sorted(CASES))
def test_shadows_match_the_ray_cast_light_with_its_bias(backend: str, case: str) -> None:
    """Ground pixel-frames whose shadow disagrees with the ray cast, away from texel blur: 0.

    Angular radius 0 keeps the light's direction and moves its map by a sub-texel offset per
    frame (map_jitter): every frame must be the hard shadow itself;
    0.01 degrees varies the light by 2e-4 rad per frame, under a texel; 30 and 45 degrees
    tilt some frames' lights to 15 degrees over the horizon, where a penumbra spans 8 units.
    The scene scaled to kilometres keeps its 0.05 bias in metres, over 100 times too small
    for its 11 m texels: the slope term adds what a horizontal receiver needs (next test).
    Peter-panning is then exactly the ray cast's: shadows start where the occluder is more
    than the bias in front of the ground, a strip of bias cos(elevation) at the wall's foot.
    """
    radius, scale, elevation = CASES[case]
    pipeline = shadow_pipeline(radius, scale, elevation)
    with warns_if(case == "tiny-0.01deg", "penumbrae are at most .* hardly visible"):
        result = shadow_frames(pipeline, backend)
    clear = result["clear"]
    wrong = int(np.sum(clear & (result["rendered"] != result["expected"])))
    shadowed = int(np.sum(clear & ~result["expected"]))
    print(
        f"{case}: {clear.shape[0]} frames, {clear.mean():.3f} of pixel-frames on ground clear "
        f"of texel blur, {shadowed} shadowed, {wrong} wrong; bias {result['bias']:.3g} = "
        f"{result['bias'] / result['texel']:.2f} texels"
    )
    assert clear.shape[0] == 8
    assert shadowed > 50, "the shadow must be in view"
    assert wrong == 0


@pytest.mark.parametrize("scale", [1.0, 1e3])
@pytest.mark.parametrize("elevation", [10.0, 35.0, 60.0, 85.0])
def test_a_lit_plane_stays_lit(backend: str, elevation: float, scale: float) -> None:
    """Ground and flat-cell pixel-frames shadowed with nothing above them: 0 (no acne).

    Flat cells on the ground and no occluder: every s_i must be 1 for lights from 5 to 90
    degrees (5 degrees of angular radius around 10 to 85), in a 38-unit and a 38-km scene
    (texels of 0.05 and 52 units), with the default bias of 0.05 (world units). A horizontal
    receiver's map depth changes by cot(elevation) per unit across a texel, so it shadows itself
    unless the bias exceeds cot(elevation) / 2 texels: 0.3 units in the small scene and 300 in
    the large one at 5 degrees. The slope term adds 0.75 texel x tan(angle to the light) to
    each pixel's bias, cot(elevation) for a horizontal one, in both scenes alike.
    """
    cells = [
        {"x": i * 1.0, "y": j * 1.0, "width": 0.9, "depth": 0.9, "height": 0.0, "color": GROUND}
        for i in range(3)
        for j in range(3)
    ]
    pipeline = shadow_pipeline(5.0, scale, elevation, boxes=cells)
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        plan = renderer.plan
        dark = total = 0
        for i in range(plan.frames):
            renderer.step(1)
            frame, albedo = renderer.image("frame"), renderer.image("albedo")
            normal = renderer.image("normal")
            lit = (
                albedo
                * np.maximum(normal @ plan.samples["light_dir"][i].astype(np.float32), 0)[..., None]
            )
            covered = renderer.image("depth") < 1.0
            dark += int(np.sum(covered & (np.abs(frame[..., :3] - lit).max(axis=-1) > 1e-6)))
            total += int(covered.sum())
    print(
        f"elevation {elevation}, scale {scale:g}: {dark} of {total} pixel-frames shadowed; "
        f"bias {shading_uniform(plan, 'shadow_bias'):.2e} + "
        f"{shading_uniform(plan, 'shadow_slope_bias'):.2e} x tan window units"
    )
    assert dark == 0


def test_without_the_slope_term_a_km_scene_shadows_itself(
    backend: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same count with the bias's slope term and rounding room switched off: the km
    scene is covered in acne."""
    monkeypatch.setattr(planner, "SHADOW_SLOPE", 0.0)
    monkeypatch.setattr(planner, "SHADOW_ROUNDING", 0.0)
    cells = [
        {"x": i * 1.0, "y": j * 1.0, "width": 0.9, "depth": 0.9, "height": 0.0, "color": GROUND}
        for i in range(3)
        for j in range(3)
    ]
    with mfpipe.Renderer(shadow_pipeline(5.0, 1e3, 35.0, boxes=cells), backend=backend) as r:
        r.step(1)
        frame, albedo = r.image("frame"), r.image("albedo")
        lit = albedo * np.maximum(r.image("normal") @ r.plan.samples["light_dir"][0], 0)[..., None]
        covered = r.image("depth") < 1.0
        dark = float(np.mean((np.abs(frame[..., :3] - lit).max(axis=-1) > 1e-6)[covered]))
    print(f"without the slope term: {dark:.2f} of the km scene's pixels shadow themselves")
    assert dark > 0.2
