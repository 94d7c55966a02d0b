"""The ray-traced reference against analytic cases, and against the converged rasterizers.

Each effect's limit is checked on a scene whose answer is known without the ray tracer: the
exact pixel coverage of a slanted square's edges (anti-aliasing), the circle of confusion of a
small square off the focal plane (thin lens), the penumbra of a disc light behind a wall edge
(soft shadows) and the occlusion of a ground point beside a wall (the right-angle corner),
the last two integrated by float64 quadrature here. Then the default scene without SSAO
(where rasterizer and ray tracer model the same thing) agrees with each backend's converged
multi-frame, and with SSAO the gap of screen space shows.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from mfpipe import effects, load, metrics, raytrace, references
from mfpipe.camera import camera_setup
from mfpipe.default import default_pipeline
from mfpipe.prepare import prepare_scene
from tests.helpers import boxes_pipeline, ground_hits, polygon_coverage

WHITE, BLACK = "#ffffff", "#000000"
FLAT = {"ambient": 1.0, "intensity": 0.0}
"""Light that shades every face with its albedo (ambient 1, no direct light)."""


def top_down(x: float, y: float, height: float, fov: float, up=(0.0, 1.0, 0.0)) -> dict:
    """A camera straight above (x, y, 0) looking down."""
    return {"eye": [x, y, height], "target": [x, y, 0.0], "up": list(up), "fov": fov}


def setup(data: dict):
    """(pipeline, prepared scene, camera) of pipeline data, as the ray tracer sees them."""
    pipeline = load(data)
    scene = prepare_scene(pipeline.scene)
    return pipeline, scene, camera_setup(pipeline, scene)


def window(camera, size: tuple[int, int], local: np.ndarray) -> np.ndarray:
    """Window coordinates (x, y up, pixels) of local points through the camera (float64)."""
    clip = (camera.proj @ camera.view @ np.c_[local, np.ones(len(local))].T).T
    return (clip[:, :2] / clip[:, 3:] + 1.0) / 2.0 * np.array(size, np.float64)


def luminance(image: np.ndarray) -> np.ndarray:
    """The grey value of an image whose faces are all white (or black): its red channel."""
    assert np.allclose(image[..., 0], image[..., 2], atol=1e-6)
    return image[..., 0].astype(np.float64)


def test_pixel_box_coverage_of_straight_edges_is_exact() -> None:
    """A white square rotated 20 degrees on black: every pixel is the exact area of its box
    inside the square's window polygon (float64 clipping), within 0.03 (measured 0.020 with
    256 rays per pixel) and 0.008 on average over the edge pixels (measured 0.0055);
    interior and exterior pixels exactly 1 and 0. Through the pixel centres alone (no
    anti-aliasing) the edges are 0 or 1, more than 0.1 off on average (measured 0.19): the
    bound sees aliasing."""
    angle = math.radians(20.0)
    data = boxes_pipeline(
        [{"x": -1, "y": -1, "width": 2, "depth": 2, "height": 0, "color": WHITE}],
        scene={
            "ground": None,
            "background": BLACK,
            "light": FLAT,
            "camera": top_down(0, 0, 10, 30, (math.sin(angle), math.cos(angle), 0)),
        },
        effects=[{"type": "antialiasing"}],
        output={"size": [48, 40]},
    )
    pipeline, scene, camera = setup(data)
    corners = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float) - scene.origin
    exact = polygon_coverage(window(camera, (48, 40), corners), 48, 40)
    image = luminance(raytrace.render(pipeline, raytrace.Settings(rays=256)).image)
    edge = (exact > 0) & (exact < 1)
    miss = np.abs(image - exact)
    print(
        f"coverage: {edge.sum()} edge pixels, max miss {miss.max():.4f}, mean "
        f"{miss[edge].mean():.5f}"
    )
    assert edge.sum() > 60
    assert np.all(image[exact == 1.0] == 1.0) and np.all(image[exact == 0.0] == 0.0)
    assert miss.max() < 0.03 and miss[edge].mean() < 0.008
    data["effects"] = []
    centres = luminance(raytrace.render(load(data), raytrace.Settings(rays=1)).image)
    assert set(np.unique(centres)) <= {0.0, 1.0}
    assert np.abs(centres - exact)[edge].mean() > 0.1


def test_thin_lens_spreads_a_point_to_the_predicted_circle_of_confusion() -> None:
    """A 0.4-wide white square at depth D = 10 with the lens focused at f = 5: its image is a
    disc of radius rho = coc |D - f| / D * proj_scale = 8.96 px (lens radius coc f; the focal
    plane meets the rays from the lens disc in a disc of radius coc f |1 - f / D|) centred on
    the pinhole image. The second moment of a uniform disc is rho^2 / 2, plus 1/6 px^2 of the
    pixel box and s^2 / 6 of the square: rho from the moments within 1 %, the centroid within
    0.05 px, nothing beyond rho + the square's half diagonal + 1 px, and the energy (the
    square's area in pixels) kept within 1 %. Focused on D instead, the image stays within a
    pixel of the square's pinhole image."""
    side, depth, focal, coc, size = 0.4, 10.0, 5.0, 0.15, 64
    box = {"x": -side / 2, "y": -side / 2, "width": side, "depth": side, "height": 0}
    base = {
        "ground": None,
        "background": BLACK,
        "light": FLAT,
        "camera": top_down(0, 0, depth, 30),
    }

    def render(focus: float) -> tuple[np.ndarray, object, object]:
        data = boxes_pipeline(
            [{**box, "color": WHITE}],
            scene=base,
            effects=[
                {"type": "antialiasing"},
                {"type": "depth_of_field", "coc": coc, "focal_distance": focus},
            ],
            output={"size": [size, size]},
        )
        pipeline, scene, camera = setup(data)
        image = luminance(raytrace.render(pipeline, raytrace.Settings(rays=1024)).image)
        return image[::-1], scene, camera  # window rows: y up

    image, scene, camera = render(focal)
    centre = window(camera, (size, size), -scene.origin[None])[0]
    side_px = side * camera.proj_scale / depth
    rho = coc * abs(depth - focal) / depth * camera.proj_scale
    ys, xs = np.mgrid[0:size, 0:size] + 0.5
    energy = image.sum()
    cx, cy = (image * xs).sum() / energy, (image * ys).sum() / energy
    r2 = (xs - cx) ** 2 + (ys - cy) ** 2
    moment = (image * r2).sum() / energy
    measured = math.sqrt(2.0 * (moment - 1.0 / 6.0 - side_px**2 / 6.0))
    print(
        f"thin lens: rho {measured:.3f} px (predicted {rho:.3f}), centroid off by "
        f"{np.hypot(cx - centre[0], cy - centre[1]):.4f} px, energy {energy:.4f} "
        f"(square {side_px**2:.4f} px^2)"
    )
    assert rho > 8.0
    assert abs(measured / rho - 1.0) < 0.01
    assert np.hypot(cx - centre[0], cy - centre[1]) < 0.05
    assert abs(energy / side_px**2 - 1.0) < 0.01
    assert np.all(image[np.sqrt(r2) > rho + side_px * 0.71 + 1.0] == 0.0)
    sharp, _, _ = render(depth)
    assert np.all(sharp[np.hypot(xs - centre[0], ys - centre[1]) > side_px * 0.71 + 1.0] == 0.0)


def disc_quadrature(rings: int = 200, spokes: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """(k, 2) midpoints of a polar grid on the unit disc and their area weights (sum pi)."""
    r_edges = np.linspace(0.0, 1.0, rings + 1)
    r = 0.5 * (r_edges[1:] + r_edges[:-1])
    phi = (np.arange(spokes) + 0.5) * 2 * np.pi / spokes
    rr, pp = np.meshgrid(r, phi, indexing="ij")
    weights = (0.5 * (r_edges[1:] ** 2 - r_edges[:-1] ** 2))[:, None] * (2 * np.pi / spokes)
    points = np.stack([rr * np.cos(pp), rr * np.sin(pp)], axis=-1).reshape(-1, 2)
    return points, np.broadcast_to(weights, rr.shape).reshape(-1)


def test_disc_light_penumbra_behind_a_wall_edge() -> None:
    """A wall (x in [-1, 0], height h = 2) under a light at 45 degrees elevation from -x with
    angular radius 3 degrees: the ground beyond the wall's edge sees a growing part of the
    light's disc. Expected by quadrature over the disc (directions axis + tan(theta) * q, q
    uniform on the unit disc, each blocked where its ray meets the wall): the irradiance
    mean of l.z V within 0.03 per pixel (measured 0.017) and 0.008 along the mean of the 16
    rows (measured 0.005), 0 where the whole disc is hidden. The penumbra spans
    2 d tan(theta) / sin(45) on the ground (d = h / sin 45 the distance to the edge), about
    0.42, and its 10-90 % width is that times the disc segment's (s90 - s10) / 2: the
    measured one within 3 % (measured 0.4 %)."""
    h, theta, elevation = 2.0, 3.0, math.radians(45.0)
    size = (128, 16)
    axis = np.array([-math.cos(elevation), 0.0, math.sin(elevation)])
    data = boxes_pipeline(
        [{"x": -1, "y": -20, "width": 1, "depth": 40, "height": h, "color": WHITE}],
        scene={
            "ground": {"color": WHITE, "z": 0.0, "margin": 0.5},
            "light": {
                "direction": axis.tolist(),
                "angular_radius": theta,
                "ambient": 0.0,
                "intensity": 1.0,
            },
            "camera": top_down(h, 0.0, 5.0, 1.5),
        },
        effects=[{"type": "soft_shadows"}],
        output={"size": list(size)},
    )
    pipeline, scene, camera = setup(data)
    image = luminance(raytrace.render(pipeline, raytrace.Settings(rays=64, light_samples=16)).image)
    ground = (ground_hits(camera, size, 0.0 - scene.origin[2]) + scene.origin)[0]
    points, weights = disc_quadrature()
    t1, t2 = np.array([0.0, 1.0, 0.0]), np.cross(axis, [0.0, 1.0, 0.0])
    tilted = axis + math.tan(math.radians(theta)) * (points[:, :1] * t1 + points[:, 1:] * t2)
    light = tilted / np.linalg.norm(tilted, axis=1, keepdims=True)
    s = -ground[:, :1] / light[:, 0]  # ray length to the wall's face x = 0 (rows see one x)
    height = s * light[:, 2]
    side = ground[:, 1:2] + s * light[:, 1]
    blocked = (height >= 0.0) & (height <= h) & (np.abs(side) <= 20.0)
    expected = ((~blocked) * light[:, 2] * weights).sum(axis=-1) / np.pi
    miss = np.abs(image - expected[None, :])
    profile = image.mean(axis=0)
    x = ground[:, 0]
    lit = expected.max()
    x10, x90 = (np.interp(level * lit, profile, x) for level in (0.1, 0.9))
    segment = np.linspace(-1.0, 1.0, 200001)
    shape = 1.0 - (np.arccos(segment) - segment * np.sqrt(1.0 - segment**2)) / np.pi
    s10, s90 = (np.interp(level, shape, segment) for level in (0.1, 0.9))
    d = h / math.sin(elevation)
    width = 2.0 * d * math.tan(math.radians(theta)) / math.sin(elevation)
    along = np.abs(profile - expected).max()
    print(
        f"penumbra: max miss {miss.max():.4f} (row mean {along:.4f}), 10-90 width "
        f"{x90 - x10:.4f} (predicted {width * (s90 - s10) / 2:.4f}), full width {width:.4f}"
    )
    assert expected.min() == 0.0 and np.all(image[:, expected == 0.0] == 0.0)
    assert np.all(np.diff(profile) >= -0.01)
    assert miss.max() < 0.03 and along < 0.008
    assert abs((x90 - x10) / (width * (s90 - s10) / 2) - 1.0) < 0.03


QUADRATURE = 400
"""Polar steps of the hemisphere quadrature (4x as many azimuth steps)."""


def corner_occlusion(a: float, radius: float, bias: float) -> float:
    """A of the ground point at distance a from an infinite wall, by midpoint quadrature over
    the hemisphere (1/pi) * integral of V(w) cos(w, n) dw: the ray along w meets the wall at
    t = a / -w.x, blocked where t < radius and t w.z > bias."""
    theta = (np.arange(QUADRATURE) + 0.5) * (np.pi / 2) / QUADRATURE
    phi = (np.arange(4 * QUADRATURE) + 0.5) * (2 * np.pi) / (4 * QUADRATURE)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    wx, wz = np.sin(th) * np.cos(ph), np.cos(th)
    t = a / np.maximum(-wx, 1e-12)  # beyond the radius where the ray leaves the wall
    term = np.where((t < radius) & (t * wz > bias), wz, 0.0)
    dw = np.sin(th) * (np.pi / 2 / QUADRATURE) ** 2
    return float((term * dw).sum() / np.pi)


@pytest.mark.slow
def test_occlusion_of_a_right_angle_corner() -> None:
    """Ground points at distance a from a tall wall, ao = 1 - intensity * A(a) with A the
    cosine-weighted share of the hemisphere the wall blocks within the radius (radius 1, bias
    0.01, intensity 1.5), computed by quadrature here: within 0.015 from a = 0.05 to 1.25,
    and 1 exactly beyond the radius. Towards the foot of the wall A approaches 1/2 (half the
    cosine-weighted hemisphere is wall)."""
    radius, bias, intensity = 1.0, 0.01, 1.5
    size = (96, 8)
    data = boxes_pipeline(
        [{"x": -3, "y": -20, "width": 3, "depth": 40, "height": 3, "color": WHITE}],
        scene={
            "ground": {"color": WHITE, "z": 0.0, "margin": 0.5},
            "light": FLAT,
            "camera": top_down(0.65, 0.0, 5.0, 1.8),
        },
        effects=[{"type": "ssao", "radius": radius, "bias": bias, "intensity": intensity}],
        output={"size": list(size)},
    )
    pipeline, scene, camera = setup(data)
    image = luminance(raytrace.render(pipeline, raytrace.Settings(rays=256, ao_samples=8)).image)
    ground = ground_hits(camera, size, 0.0 - scene.origin[2]) + scene.origin
    a = ground[0, :, 0]
    columns = np.flatnonzero((a > 0.05) & (a < 1.25))
    expected = np.array([1.0 - intensity * corner_occlusion(a[c], radius, bias) for c in columns])
    measured = image[:, columns].mean(axis=0)
    miss = np.abs(measured - np.clip(expected, 0, 1))
    print(f"corner: ao {measured.min():.3f}..{measured.max():.3f}, max miss {miss.max():.4f}")
    assert len(columns) > 60 and expected.min() < 0.6
    assert miss.max() < 0.015
    assert np.all(image[:, a > radius + 0.01] == 1.0)


def test_a_distance_blend_follows_its_table_over_the_hit_distance() -> None:
    """The white top of a wide box seen from 5 above, blended to black by f(d) = d / 10 (a
    two-entry table, step 10): every pixel is f at the distance of its hit from the eye."""
    from mfpipe.raytrace.trace import trace_scene

    data = boxes_pipeline(
        [{"x": -10, "y": -10, "width": 20, "depth": 20, "height": 1, "color": WHITE}],
        scene={"light": FLAT, "camera": top_down(0.0, 0.0, 6.0, 40.0)},
        output={"size": [24, 16]},
    )
    pipeline, scene, camera = setup(data)
    blend = raytrace.DistanceBlend(np.zeros(3), np.array([0.0, 1.0]), 10.0)
    m = dataclasses.replace(raytrace.model(pipeline, scene), blend=blend)
    image = trace_scene(scene, m, raytrace.Settings(rays=1)).image
    top = ground_hits(camera, (24, 16), 1.0 - scene.origin[2])
    distance = np.linalg.norm(top - camera.eye, axis=-1)
    assert np.allclose(image[..., :3], (distance / 10.0)[..., None], atol=1e-5)
    assert distance.max() - distance.min() > 0.5


def test_the_same_settings_give_the_same_image_bit_for_bit() -> None:
    """Fixed tables and hashes: equal settings render equal bytes, another seed other noise."""
    data = default_pipeline().model_dump()
    data["output"]["size"] = [48, 27]
    pipeline = load(data)
    settings = raytrace.Settings(rays=8, light_samples=2, ao_samples=2)
    first, again = (raytrace.render(pipeline, settings).image for _ in range(2))
    other = raytrace.render(
        pipeline, raytrace.Settings(rays=8, light_samples=2, ao_samples=2, seed=1)
    ).image
    assert first.shape == (27, 48, 4) and first.dtype == np.float32
    assert np.array_equal(first, again)
    assert np.all(first[..., 3] == 1.0)
    assert not np.array_equal(first, other)


NO_SSAO_BOUND = 0.006
"""RMSE of the ray-traced default scene without SSAO (160 x 90) against the 256-frame
converged rasterizers: measured 0.0033 on both backends (49.7 dB), most of it the two images'
remaining noise (the reference's own, between two seeds over sqrt 2: 0.0025), the rest the
shadow map's texels and bias. With SSAO the gap grows by what screen space cannot see."""


@pytest.mark.slow
def test_raytraced_default_scene_agrees_with_the_converged_rasterizer(backend: str) -> None:
    """AA, DoF and soft shadows of the default scene: ray-traced and the 256-frame converged
    multi-frame within NO_SSAO_BOUND RMSE. With SSAO the rays see what the depth buffer
    hides, so the gap is larger (a finding about SSAO, printed, bounded below: it must
    show)."""
    data = default_pipeline().model_dump()
    data["output"]["size"] = [160, 90]
    with_ssao = load(data)
    data["effects"] = [e for e in data["effects"] if e["type"] != "ssao"]
    without = load(data)
    rmse = {}
    for name, pipeline in (("without SSAO", without), ("with SSAO", with_ssao)):
        converged = references.converged(pipeline, backend, frames=256, use_cache=False)
        traced = references.raytraced(pipeline, use_cache=False)
        rmse[name] = metrics.rmse(converged, traced)
    print(f"{backend}: ray-traced vs converged RMSE {rmse}")
    assert rmse["without SSAO"] < NO_SSAO_BOUND
    assert rmse["with SSAO"] > 2 * rmse["without SSAO"]


def test_independent_reference_is_raytraced_for_every_effect_and_all_together(
    tmp_path, monkeypatch
) -> None:
    """Each effect alone and all four together get the 'raytraced' reference, cached by
    content (a second call reads the file: equal image); a rule that names no reference
    leaves the pipeline without one."""
    monkeypatch.setenv("MFPIPE_CACHE", str(tmp_path))
    stacks = [
        {"type": "antialiasing"},
        {"type": "depth_of_field", "coc": 0.03},
        {"type": "ssao", "radius": 0.6},
        {"type": "soft_shadows", "map_size": 512},
    ]
    boxes = [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2, "color": "#d95f02"}]
    for stack in [[e] for e in stacks] + [stacks]:
        pipeline = load(boxes_pipeline(boxes, effects=stack, output={"size": [24, 18]}))
        name, image = references.independent(pipeline, "moderngl")
        assert name == "raytraced" and image.shape == (18, 24, 4)
    assert len(list(tmp_path.rglob("*.exr"))) == 5
    again = references.independent(pipeline, "warp")
    assert np.array_equal(again[1], image)
    monkeypatch.setattr(type(effects.BY_TYPE["ssao"]), "reference", None)
    assert references.independent(pipeline, "moderngl") is None


@pytest.mark.parametrize("count", [1, 7, 64])
def test_sample_tables_are_even(count: int) -> None:
    """R_d tables: count distinct points in [0, 1)^d, every coordinate's mean within 1/count
    of 1/2 (even spread, no strata count to choose)."""
    from mfpipe.raytrace.samples import kronecker

    table = kronecker(count, 4)
    assert table.shape == (count, 4) and np.all((table >= 0) & (table < 1))
    assert len(np.unique(table, axis=0)) == count
    assert np.all(np.abs(table.mean(axis=0) - 0.5) <= 1.0 / count)
