"""The effects converge the way the method says, on every backend (small images, few frames).

Each test bounds one measured quantity; its docstring says which, and why the bound holds for
any correct backend (the samples are the plan's, identical on every backend).
"""

from __future__ import annotations

import numpy as np
import pytest

import mfpipe
from mfpipe import conventions as cv
from mfpipe import plugins
from mfpipe.srgb import srgb_to_linear
from tests.helpers import (
    STALLS,
    boxes_pipeline,
    pixel_indices,
    polygon_coverage,
    stalls,
    warns_if,
    window_points,
)

GROUND = np.float32(srgb_to_linear((0.82, 0.82, 0.8)))
"""Linear albedo of the default ground plane."""


def test_antialiasing_converges_to_exact_area_coverage(backend: str) -> None:
    """Mean |estimated - exact| coverage over the edge pixels of a black square on white.

    The camera looks straight down, rotated about its axis, so the box top is a slanted
    rectangle and the only visible face: a pixel's value is exactly 1 - (its covered area)
    once the sub-pixel jitter has box-filtered it. At n = 1 every pixel is 0 or 1 (aliased),
    and the mean error is that of rounding a coverage, about 0.2 (0.25 for uniform coverages).
    A stratified 64-sample kernel estimates an edge crossing to about 1/64 of a pixel per axis,
    so the error at 64 frames is a few hundredths; 0.04 and a factor 4 below n = 1 leave room.
    """
    size = (96, 72)
    pipeline = boxes_pipeline(
        [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 0.2, "color": "#000000"}],
        scene={"ground": None,
               "camera": {"eye": [0.5, 0.5, 4.0], "target": [0.5, 0.5, 0.0], "up": [1, 0.35, 0]}},
        effects=[{"type": "antialiasing"}],
        output={"size": list(size)},
    )
    errors, edge = {}, None
    for n in (1, 64):
        with mfpipe.Renderer(pipeline, backend=backend, frames=n) as renderer:
            if edge is None:
                top = np.array([[0, 0, 0.2], [1, 0, 0.2], [1, 1, 0.2], [0, 1, 0.2]], np.float64)
                exact = polygon_coverage(window_points(renderer, top), *size)
                edge = (exact > 0.0) & (exact < 1.0)
            renderer.run()
            estimate = 1.0 - renderer.image()[..., 0]
        assert np.abs(estimate - exact)[~edge].max() < 1e-6, "pixels off the edge must be exact"
        if n == 1:
            assert set(np.unique(estimate[edge])) <= {0.0, 1.0}, "one frame must be aliased"
        errors[n] = float(np.abs(estimate - exact)[edge].mean())
    assert errors[1] > 0.1
    assert errors[64] < 0.04
    assert errors[64] < errors[1] / 4


POSTS = [
    {"x": -4.2 + 2.0 * k, "y": 3.0 * k, "width": 0.4, "depth": 0.4, "height": 1.5,
     "color": "#1b9e77"}
    for k in range(1, 5)
]
"""Thin posts in a diagonal row, each at its own depth; the second stands at the camera target."""


def test_depth_of_field_blurs_off_the_focal_plane_only(backend: str) -> None:
    """Max |DoF MF - pinhole MF| around each post (both with the same anti-aliasing samples).

    The lens offset of a point at view depth z is coc * (z - f) in view units, zero on the
    focal plane. The focal post (at the target, f = eye-target distance) spans +-0.3 in depth,
    so its points move by at most 0.03 * 0.3 world units, under 0.1 pixel: its silhouette
    pixels change by less than 0.1 * contrast (< 0.08). The other posts stand 2.8 or more
    from the focal plane: they move by about a pixel or more, and their silhouettes change by
    far more than 0.1; the mean over their boxes is well above that of the focal post.
    """
    scene = {"ground": {"margin": 1.5},
             "camera": {"eye": [0.0, -8.0, 6.0], "target": [0.0, 6.2, 0.75]}}
    aa = {"type": "antialiasing"}
    dof = {"type": "depth_of_field", "coc": 0.03}
    images = {}
    for name, effects in (("pinhole", [aa]), ("lens", [aa, dof])):
        pipeline = boxes_pipeline(POSTS, scene=scene, effects=effects, frames=32,
                                  output={"size": [128, 96]})
        with mfpipe.Renderer(pipeline, backend=backend) as renderer:
            renderer.run()
            images[name] = renderer.image()
    difference = np.abs(images["lens"] - images["pinhole"])[..., :3].max(axis=-1)
    height = renderer.plan.size[1]
    stats = []
    for post in POSTS:
        corners = [[post["x"] + dx * 0.4, post["y"] + dy * 0.4, dz * 1.5]
                   for dx in (0, 1) for dy in (0, 1) for dz in (0, 1)]
        win = window_points(renderer, np.array(corners))
        x0, y0 = np.floor(win.min(0)).astype(int) - 3
        x1, y1 = np.ceil(win.max(0)).astype(int) + 3
        box = difference[max(height - y1, 0) : height - y0, max(x0, 0) : x1]
        stats.append((float(box.max()), float(box.mean())))
    focal = stats[1]
    assert focal[0] < 0.08, f"the focal post must stay sharp: {stats}"
    for k in (0, 2, 3):
        assert stats[k][0] > 0.1, f"post {k} off the focal plane must blur: {stats}"
        assert stats[k][1] > 3 * focal[1], f"post {k} must blur more than the focal post: {stats}"


def test_ssao_darkens_inner_corners_and_not_open_ground(backend: str) -> None:
    """Mean over 16 frames of the ao buffer at ground points beside a wall and far from it.

    A ground point 0.04 from the foot of a 1-high wall has the wall within the 0.5 radius over
    about half of its cosine-weighted hemisphere, so half its directions are blocked. The
    bound 0.95 asks for at least 5 % occlusion. A ground point farther than the radius from
    every box sees only ground or the boxes behind its points: no direction is blocked and ao
    is 1 (bounded at 0.999 for rounding).
    """
    pipeline = boxes_pipeline(
        [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}],
        scene={"ground": {"margin": 1.5},
               "camera": {"eye": [3.5, -3.5, 3.5], "target": [0.5, 0.5, 0.2]}},
        effects=[{"type": "ssao", "radius": 0.5}],
        frames=16,
        output={"size": [128, 96]},
    )
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        total = np.zeros(renderer.plan.size[::-1])
        for _ in range(renderer.frames):
            renderer.step(1)
            total += renderer.image("ao")
        ao = total / renderer.frames
        along = np.linspace(0.15, 0.85, 8)
        front = pixel_indices(renderer, [(x, -0.04, 0.0) for x in along])
        side = pixel_indices(renderer, [(1.04, y, 0.0) for y in along])
        far = pixel_indices(renderer, [(1.6, -0.6, 0), (-0.6, -0.6, 0), (1.6, 1.6, 0),
                                       (0.5, -0.6, 0), (1.6, 0.5, 0), (-0.6, 1.6, 0)])
    assert ao[front].mean() < 0.95
    assert ao[side].mean() < 0.95
    assert ao[far].min() > 0.999


@pytest.mark.parametrize("radii", [(1.0, 2.0, 4.0)])
def test_soft_shadow_penumbra_grows_with_angular_radius(backend: str, radii: tuple) -> None:
    """Number of ground pixels strictly between the umbra and the lit ground, per light size.

    The penumbra behind an occluder edge at distance D is about 2 D tan(angular radius) wide,
    so its area grows about linearly with the radius, plus a constant of about a pixel along
    the edge from pixel and shadow-map discretisation. The count must grow with each step and
    the largest light (4x the smallest) must give more than twice the smallest's count.
    """
    counts = []
    for radius in radii:
        pipeline = boxes_pipeline(
            [{"x": 0, "y": 0, "width": 0.6, "depth": 0.6, "height": 2}],
            scene={"ground": {"margin": 4.0},
                   "camera": {"eye": [3.0, -4.0, 4.0], "target": [1.4, 0.3, 0.0]},
                   "light": {"direction": [-1.0, 0.2, 1.2], "angular_radius": radius}},
            effects=[{"type": "soft_shadows", "map_size": 1024}],
            frames=32,
            output={"size": [128, 96]},
        )
        with mfpipe.Renderer(pipeline, backend=backend) as renderer:
            renderer.run()
            value = renderer.image()[..., 0]
            ground = np.all(renderer.image("albedo") == GROUND, axis=-1)
        low, high = value[ground].min(), value[ground].max()
        margin = 0.02 * (high - low)
        assert high - low > 0.2, "the shadow must be visible on the ground"
        counts.append(int(np.sum(ground & (value > low + margin) & (value < high - margin))))
    assert counts == sorted(counts) and len(set(counts)) == len(counts), counts
    assert counts[-1] > 2 * counts[0], counts


SCENE_BOXES = [
    {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2, "color": "#d95f02"},
    {"x": 1.5, "y": 0.2, "width": 1, "depth": 1.5, "height": 1, "color": "#1b9e77"},
]
ALL_EFFECTS = [{"type": "antialiasing"}, {"type": "depth_of_field", "coc": 0.02},
               {"type": "ssao", "radius": 0.5}, {"type": "soft_shadows", "map_size": 512}]


@pytest.mark.slow
def test_rgba8_accumulation_stops_improving_where_float_does_not(backend: str) -> None:
    """RMSE of the running multi-frame against an independent 512-frame rgba32f reference.

    With weight 1/(i+1), an 8-bit target rounds away every update smaller than half a step,
    |IF - acc| / (i+1) < 0.5/255: for differences of 0.1 that happens after about 50 frames,
    so the rgba8 error stops falling (here it drifts up, about 2x, as the frozen values miss
    the later frames) while the float error keeps falling (about 4x from 32 to 256 frames for
    these stratified kernels). Bounds: rgba8 at 256 frames is no better than 0.8 x its error
    at 32; rgba32f at 256 is below 0.6 x its error at 32 and below half of rgba8's at 256.
    """
    def pipeline(fmt: str, frames: int) -> dict:
        return boxes_pipeline(SCENE_BOXES, effects=ALL_EFFECTS[:1] + ALL_EFFECTS[2:],
                              frames=frames, output={"size": [64, 48]},
                              accumulation={"format": fmt})

    reference = mfpipe.render(pipeline("rgba32f", 512), backend=backend).image[..., :3]
    errors: dict[str, dict[int, float]] = {}
    for fmt in ("rgba32f", "rgba8"):
        errors[fmt] = {}
        stalled = warns_if(stalls({"format": fmt}, 256), STALLS)
        with stalled, mfpipe.Renderer(pipeline(fmt, 256), backend=backend) as renderer:
            for stop in (32, 256):
                renderer.step(stop - renderer.frame)
                image = renderer.image()[..., :3]
                errors[fmt][stop] = float(np.sqrt(np.mean((image - reference) ** 2)))
    assert errors["rgba8"][256] > 0.8 * errors["rgba8"][32], errors
    assert errors["rgba32f"][256] < 0.6 * errors["rgba32f"][32], errors
    assert errors["rgba32f"][256] < 0.5 * errors["rgba8"][256], errors


@pytest.mark.parametrize(
    "accumulation",
    [{"format": "rgba32f"}, {"format": "rgba8", "rounding": "stochastic", "seed": 5}],
    ids=["rgba32f", "rgba8-stochastic"],
)
def test_same_pipeline_and_seed_give_identical_bytes(backend: str, accumulation: dict) -> None:
    """The multi-frame of all four effects, rendered twice, must be bit-for-bit the same.

    Samples come from the plan (seeded), noise from the shared integer hash, and a backend has
    no other source of randomness, so any difference is a bug (uninitialised memory, a race).
    """
    if accumulation.get("rounding") == "stochastic":
        _require(backend, "stochastic")
    pipeline = boxes_pipeline(SCENE_BOXES, effects=ALL_EFFECTS, frames=8,
                              output={"size": [64, 48]}, accumulation=accumulation)
    first = mfpipe.render(pipeline, backend=backend).image
    second = mfpipe.render(pipeline, backend=backend).image
    assert first.tobytes() == second.tobytes()


def test_ssao_only_pipeline_renders_geometry_in_frame_zero_only(backend: str) -> None:
    """Pass counts of an SSAO-only pipeline (profiled): geometry once, the others every frame.

    Nothing the geometry pass reads varies without AA or DoF, so the plan marks it dirty in
    frame 0 only and the G-buffer is reused; SSAO, shade and accumulate run in all n frames.
    """
    pipeline = boxes_pipeline(SCENE_BOXES, effects=[{"type": "ssao"}], frames=6,
                              output={"size": [32, 24]})
    result = mfpipe.render(pipeline, backend=backend, profile=True)
    counts = {name: len(times) for name, times in result.pass_times.items()}
    assert counts == {"geometry": 1, "ssao": 6, "shade": 6, "accumulate": 6}


def _require(backend: str, capability: str) -> None:
    """Skip unless the backend declares the capability."""
    if capability not in plugins.create(backend).capabilities:
        pytest.skip(f"{backend} does not declare {capability!r}")


@pytest.mark.parametrize(
    "accumulation",
    [{"format": "rgba32f"}, {"format": "rgba16f"}, {"format": "rgba8"},
     {"format": "rgba8", "rounding": "stochastic", "seed": 3}],
    ids=["rgba32f", "rgba16f", "rgba8", "rgba8-stochastic"],
)
def test_accumulation_stores_exactly_the_conventions_rounding(
    backend: str, accumulation: dict
) -> None:
    """Every stored value equals the conventions' rounding of the float32 blend, bit for bit.

    After each frame, acc_i must equal what numpy computes from the read-back IF and previous
    multi-frame: rgba32f conventions.compensated_blend (its residual followed in numpy from 0:
    equal inputs give equal residuals), the others round(acc_{i-1} + (IF_i - acc_{i-1}) * w_i),
    frame 0 round(IF_0): rgba16f as numpy's float16 cast
    (IEEE round to nearest even; Mesa llvmpipe's own float32 -> half store truncates, so a
    backend that relies on the driver fails here), rgba8 as floor(v * 255 + u) / 255 clamped,
    u = 0.5 or the shared noise of (x, y from the bottom row, frame, seed).
    """
    fmt = accumulation["format"]
    if fmt not in plugins.create(backend).capabilities:
        pytest.skip(f"{backend} does not declare {fmt!r}")
    stochastic = accumulation.get("rounding") == "stochastic"
    if stochastic:
        _require(backend, "stochastic")
    pipeline = boxes_pipeline(SCENE_BOXES, effects=ALL_EFFECTS, frames=6,
                              output={"size": [64, 48]}, accumulation=accumulation)
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        width, height = renderer.plan.size
        ys, xs = np.mgrid[0:height, 0:width]
        previous = residual = np.zeros((height, width, 4), np.float32)
        for i in range(renderer.frames):
            renderer.step(1)
            frame = renderer.image("frame")[::-1]
            stored = renderer.image()[::-1]
            blend = previous + (frame - previous) * np.float32(1.0 / (i + 1)) if i else frame
            if fmt == "rgba32f":
                expected, residual = cv.compensated_blend(previous, residual, frame, 1 / (i + 1))
                assert i < 2 or np.any(residual != 0), "the residual must be in use"
            elif stochastic:
                u = cv.noise_unit(xs, ys, i, accumulation["seed"])[..., None]
                steps = np.floor(np.clip(blend, 0, 1) * np.float32(255.0) + u)
                expected = (np.minimum(steps, 255) / np.float32(255.0)).astype(np.float32)
            else:
                expected = cv.quantize(blend, fmt)
            assert np.array_equal(stored, expected), f"frame {i}"
            previous = stored


@pytest.mark.parametrize(
    "accumulation",
    [{"format": "rgba32f"}, {"format": "rgba16f"},
     {"format": "rgba8", "rounding": "stochastic", "seed": 3}],
    ids=["rgba32f", "rgba16f", "rgba8-stochastic"],
)
def test_restart_gives_the_fresh_multi_frame_bit_for_bit(backend: str, accumulation: dict) -> None:
    """After restart() the targets still hold the old multi-frame: frame 0 must replace it.

    acc + (IF - acc) * 1 is not IF in floating point (IF - acc rounds), and a stale rgba32f
    residual would carry the old run into the new one; frame 0 therefore stores round(IF_0)
    and zeroes the residual. Restarted after 3 of 6 frames, the run must equal a fresh one.
    """
    pipeline = boxes_pipeline(SCENE_BOXES, effects=ALL_EFFECTS, frames=6,
                              output={"size": [64, 48]}, accumulation=accumulation)
    fresh = mfpipe.render(pipeline, backend=backend).image
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        renderer.step(3)
        old = renderer.image()
        renderer.restart()
        renderer.run()
        again = renderer.image()
    assert not np.array_equal(old, fresh)
    assert np.array_equal(again, fresh)


def test_shading_follows_the_conventions_formula(backend: str) -> None:
    """The IF equals albedo * (ambient * ao + intensity * max(n.l, 0)) from the read-back buffers.

    Without a shadow pass s = 1; albedo, normal and ao are the backend's own buffers, so the
    only freedom left is float32 rounding of the formula (a few ulp), and the background is
    exact. Bound: 1e-6 absolute on values below 1.2.
    """
    pipeline = boxes_pipeline(SCENE_BOXES, effects=[{"type": "ssao", "radius": 0.5}],
                              frames=2, output={"size": [64, 48]})
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        renderer.step(1)
        plan = renderer.plan
        light = plan.samples.frame(0)["light_dir"]
        albedo, normal = renderer.image("albedo"), renderer.image("normal")
        ao, frame = renderer.image("ao"), renderer.image("frame")
        depth = renderer.image("depth")
    lit = np.maximum(normal @ light, 0)
    expected = albedo * (np.float32(plan.light_ambient) * ao
                         + np.float32(plan.light_intensity) * lit)[..., None]
    covered = depth > 0.0
    expected[~covered] = plan.background
    assert np.abs(frame[..., :3] - expected).max() < 1e-6
    assert np.all(frame[..., 3] == 1.0)
    assert np.all(ao[~covered] == 1.0) and np.all(normal[~covered] == 0.0)
