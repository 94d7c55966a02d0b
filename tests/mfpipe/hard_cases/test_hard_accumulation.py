"""Hard cases of accumulation: 8-bit stalls, stochastic rounding, 16f near its limit, long runs.

Scenes are flat colours seen straight down (light intensity 0, ambient 1, so an IF pixel is
exactly an albedo or the background) with one pixel per world unit at the box top: the IFs are
known values and every bound below follows from the rounding rules of mfpipe.conventions.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import mfpipe
from mfpipe import conventions as cv
from mfpipe.plan import (
    TYPICAL_DIFFERENCE,
    make_plan,
    resolvable_frames,
)
from mfpipe.prepare import prepare_scene
from mfpipe.srgb import srgb_to_linear
from mfpipe_schemas import Pipeline
from tests.helpers import STALLS, SUBPIXEL, boxes_pipeline, stalls, warns_if

LOW, HIGH = 0.5, 0.59
"""Linear levels of the low-contrast scenes: IF - acc never exceeds 0.09 (+ half a step)."""


def grey(linear: float) -> list[float]:
    """The sRGB grey whose linear value is `linear` (inverse of srgb_to_linear)."""
    c = 1.055 * linear ** (1 / 2.4) - 0.055
    return [c, c, c]


def flat_pipeline(
    size: tuple[int, int],
    frames: int,
    accumulation: dict,
    stripes: list[tuple[float, float]],
    up: tuple[float, float, float] = (0.0, 1.0, 0.0),
    levels: tuple[float, float] = (LOW, HIGH),
    kernel: str = "poisson",
) -> dict:
    """Flat stripes (x, width) of level 1 on a level 0 background, one pixel per world unit.

    The camera looks straight down at z = 0 with `up`: with up = +y, window x = W / 2 + x.
    """
    height = size[1]
    fov = float(np.degrees(2 * np.arctan(height / 2 / 1000.0)))
    boxes = [
        {
            "x": x,
            "y": -4 * height,
            "width": w,
            "depth": 8 * height,
            "height": 0,
            "color": grey(levels[1]),
        }
        for x, w in stripes
    ]
    return boxes_pipeline(
        boxes,
        scene={
            "ground": None,
            "background": grey(levels[0]),
            "light": {"intensity": 0.0, "ambient": 1.0},
            "camera": {"eye": [0, 0, 1000], "target": [0, 0, 0], "up": list(up), "fov": fov},
        },
        effects=[{"type": "antialiasing", "kernel": {"type": kernel}}],
        frames=frames,
        accumulation=accumulation,
        output={"size": list(size)},
    )


def float32_blend(acc: np.ndarray, frame: np.ndarray, i: int) -> np.ndarray:
    """One step of the conventions' float32 accumulation, acc + (IF - acc) * w_i, unrounded."""
    return acc + (frame - acc) * np.float32(1.0 / (i + 1))


def test_scene_levels_are_the_low_contrast_the_bounds_assume() -> None:
    """The two linear levels, as the renderer gets them, differ by 0.09 (< the planner's 0.1)."""
    low = np.float32(srgb_to_linear(tuple(grey(LOW)))[0])
    high = np.float32(srgb_to_linear(tuple(grey(HIGH)))[0])
    assert abs(low - LOW) < 1e-6 and abs(high - HIGH) < 1e-6
    assert high - low < TYPICAL_DIFFERENCE


@pytest.mark.parametrize(("fmt", "frames"), [("rgba8", 128), ("rgba16f", 640)])
def test_nearest_rounding_stalls_before_the_planned_limit(
    backend: str, fmt: str, frames: int
) -> None:
    """Last frame at which the stored multi-frame changes, against resolvable_frames(fmt).

    With |IF - acc| <= 0.09 + h (h = HALF_STEP[fmt], values in [0.5, 1)), frame i's update
    (IF - acc) / (i + 1) rounds away once it is under h: after about 0.09 / h frames (46 for
    rgba8, 369 for rgba16f), always before the planner's limit (50, 409), which is why the
    planner warns above it. It must not stall much earlier either: edge pixels near half
    coverage move by about 0.045 / (i + 1), resolved until about half the limit (the bound
    asks for a quarter). The unrounded float32 blend of the same IFs keeps
    changing after the limit, so the IFs do vary there.
    """
    limit = resolvable_frames(fmt, "nearest")
    pipeline = flat_pipeline((32, 24), frames, {"format": fmt}, [(0.3, 64.0)], (1.0, 0.35, 0.0))
    with pytest.warns(UserWarning, match=f"after about {limit} frames"):
        renderer = mfpipe.Renderer(pipeline, backend=backend)
    with renderer:
        previous = exact = np.zeros((24, 32, 4), np.float32)
        last_change, exact_changes_after_limit = -1, 0
        for i in range(frames):
            renderer.step(1)
            stored = renderer.image()
            blended = float32_blend(exact, renderer.image("frame"), i)
            if i > limit:
                exact_changes_after_limit += int(np.any(blended != exact))
            if np.any(stored != previous):
                last_change = i
            previous, exact = stored, blended
    print(
        f"{fmt} nearest: last change at frame {last_change} (limit {limit}); "
        f"max |MF - float32| {np.abs(stored - exact).max():.2e}"
    )
    assert limit / 4 < last_change < limit
    assert exact_changes_after_limit > 0


STRIPES = [(-12.55 + 4 * k, 2.0) for k in range(8)]
"""Left edges at window x = 4k + 3.45: pixel columns 4k + 3 are 0.55 covered."""
GRID_COVERAGE = 9 / 16
"""What the 16 x 16 grid kernel measures of a 0.55 coverage: 9 of its 16 sample columns."""
HALF_STEP_LEVELS = (140.5 / 255 - GRID_COVERAGE * 0.09, 140.5 / 255 + (1 - GRID_COVERAGE) * 0.09)
"""Levels 0.09 apart whose 9/16 blend is 140.5 / 255: half a step from every 8-bit value."""


def test_stochastic_rounding_removes_the_rgba8_bias(backend: str) -> None:
    """|mean(rgba8 MF) - float MF| over 2048 pixels of one history, nearest vs stochastic.

    Eight stripe edges cross their pixel columns at 0.55 coverage, so 8 x 256 pixels see the
    same IFs. With the 16 x 16 grid kernel the float MF after all 256 frames is exactly
    LOW + 9/16 (HIGH - LOW), which the levels put half a step between two 8-bit values.
    Nearest rounding stores multiples of 1/255 and stalls (frame ~46), the same in every
    pixel: by frame 256 its mean is at least half a step (1.96e-3) from the float result,
    whatever the kernel did. Stochastic rounding adds independent zero-mean noise per pixel
    (each stored value within about sqrt(0.09 / 255 / 4) = 0.009 of the float mean), so its
    mean stays within 4 sigma / sqrt(2048) = 8.4e-4 of the float result at 16, 64 and 256
    frames: it converges with the float MF instead of freezing.
    """
    low, high = (np.float32(srgb_to_linear(tuple(grey(v)))[0]) for v in HALF_STEP_LEVELS)
    converged = float(low) + GRID_COVERAGE * float(high - low)
    assert abs(converged * 255 - 140.5) < 1e-4
    stops = (16, 64, 256)
    means: dict[str, dict[int, float]] = {}
    for accumulation in (
        {"format": "rgba32f"},
        {"format": "rgba8", "rounding": "nearest"},
        {"format": "rgba8", "rounding": "stochastic", "seed": 1},
    ):
        name = accumulation.get("rounding", "float")
        pipeline = flat_pipeline(
            (32, 256), 256, accumulation, STRIPES, levels=HALF_STEP_LEVELS, kernel="grid"
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            renderer = mfpipe.Renderer(pipeline, backend=backend)
        warned = any("stops resolving" in str(w.message) for w in caught)
        assert warned == (name == "nearest"), "only nearest rounding is warned about"
        means[name] = {}
        with renderer:
            for stop in stops:
                renderer.step(stop - renderer.frame)
                columns = renderer.image()[:, 3::4, 0].astype(np.float64)
                means[name][stop] = float(columns.mean())
                if name != "stochastic":
                    assert np.all(columns == columns.flat[0]), "one history, one value"
    assert abs(means["float"][256] - converged) < 1e-6
    bias = {
        name: {n: abs(means[name][n] - means["float"][n]) for n in stops}
        for name in ("nearest", "stochastic")
    }
    to_converged = {name: {n: abs(means[name][n] - converged) for n in stops} for name in means}
    print(f"rgba8 |mean - float MF|: {bias}; |mean - converged|: {to_converged}")
    assert bias["nearest"][256] > 0.5 / 255 - 1e-6
    assert max(bias["stochastic"].values()) < 8.4e-4


@pytest.mark.slow
@pytest.mark.parametrize(
    "accumulation",
    [
        {"format": "rgba32f"},
        {"format": "rgba16f"},
        {"format": "rgba8"},
        {"format": "rgba8", "rounding": "stochastic", "seed": 2},
    ],
    ids=["rgba32f", "rgba16f", "rgba8", "rgba8-stochastic"],
)
def test_constant_image_accumulates_to_itself_in_every_format(
    backend: str, accumulation: dict
) -> None:
    """max |MF - stored(IF)| after 1, 2, 3, 100 and 2048 frames of the same IF.

    SSAO with a radius far under a pixel varies per frame only formally (every sample lands
    on its own pixel, v = 0, so ao = 1 exactly), so the planner keeps n frames of one image
    (intensity 0, which it prunes as a no-op, would plan n = 1). Frame 0 stores round(IF);
    after that IF - acc is under half a step and w <= 1/2, so nearest (8 bit) and nearest-even
    (16f) rounding return the stored value, and float32 has IF - acc = 0: the MF is round(IF)
    bit for bit in every frame. Stochastic rounding keeps each value on one of the two steps
    around IF: within one step (1/255).
    """
    fmt = accumulation["format"]
    pipeline = boxes_pipeline(
        [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1, "color": "#d95f02"}],
        effects=[{"type": "ssao", "radius": 1e-6, "bias": 0.0, "samples_per_frame": 1}],
        frames=2048,
        accumulation=accumulation,
        output={"size": [4, 4]},
    )
    worst = 0.0
    stalled = warns_if(stalls(accumulation, 2048), STALLS)
    subpixel = pytest.warns(UserWarning, match=SUBPIXEL)  # the radius is, on purpose
    with stalled, subpixel, mfpipe.Renderer(pipeline, backend=backend) as renderer:
        assert renderer.frames == 2048
        renderer.step(1)
        image = renderer.image("frame")
        assert len(np.unique(image.reshape(-1, 4), axis=0)) > 1, "the image is not one colour"
        for stop in (1, 2, 3, 100, 2048):
            renderer.step(stop - renderer.frame)
            stored = renderer.image()
            if accumulation.get("rounding") == "stochastic":
                worst = max(worst, float(np.abs(stored - image).max()))
                assert worst <= 1.0 / 255.0 + 1e-7
            else:
                assert np.array_equal(stored, cv.quantize(image, fmt)), f"frame {stop}"
        assert np.array_equal(renderer.image("frame"), image)
    print(
        f"{fmt} {accumulation.get('rounding', 'nearest')}: constant image exact"
        + (f" within {worst * 255:.2f} steps" if worst else "")
    )


LONG_FRAMES = 16384
"""Frames of the long float32 run on a backend (measured: 5 s on moderngl, 27 s on warp-cpu)."""
COMPENSATED_BOUND = 2.0**-25 + 2.0**-22
"""The most rounding can move a compensated running mean under 1 from the exact one, any n.

acc + r holds the mean of the float32 steps exactly (TwoSum); each step's y has four
roundings (IF - acc, minus r, times w_i, plus r) and w_i one, each within 2^-24 of a term no
larger than |IF - acc| w_i < w_i; later frames damp a frame-i error by (i + 1) / n, so they add
up to 2^-22 at most. Storing acc drops r: half an ulp, 2^-25 below 1.
"""


def plain_drift_bound(frames: int) -> float:
    """2^-26 (n + 1) + 2^-22: how far the plain float32 blend float32_blend can drift.

    Step i rounds acc + u (u = (IF - acc) * w_i) by at most half an ulp, 2^-25 below 1, and
    later frames damp a frame-i error by (i + 1) / n: at most 2^-25 (n + 1) / 2 in all, which
    slowly varying pixels come close to (their errors round alike for long runs of frames).
    """
    return 2.0**-26 * (frames + 1) + 2.0**-22


@pytest.mark.slow
def test_rgba32f_follows_the_compensated_formula_over_a_long_run(backend: str) -> None:
    """The backend's rgba32f MF after 16 384 frames vs compensated_blend and the exact mean.

    Anti-aliased edges through a 4 x 4 image make the IFs vary (pixels flip between 0.5 and
    0.59). The backend must store exactly what conventions.compensated_blend computes in numpy
    from the read-back IFs (bit for bit: no fused multiply-add, no other order), and that must
    stay within COMPENSATED_BOUND = 2.7e-7 of the float64 mean of the same IFs. The plain
    float32 blend of the same IFs, what rgba32f stored before, drifts over 100 times further
    (bound plain_drift_bound(16384) = 2.4e-4; measured 1.7e-4).
    """
    pipeline = flat_pipeline(
        (4, 4), LONG_FRAMES, {"format": "rgba32f"}, [(0.3, 1.1)], (1.0, 0.35, 0.0)
    )
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        acc = residual = plain = np.zeros((4, 4, 4), np.float32)
        total = np.zeros((4, 4, 4), np.float64)
        for i in range(LONG_FRAMES):
            renderer.step(1)
            frame = renderer.image("frame")
            acc, residual = cv.compensated_blend(acc, residual, frame, 1.0 / (i + 1))
            plain = float32_blend(plain, frame, i)
            total += frame
        stored = renderer.image()
    mean = total / LONG_FRAMES
    drift = float(np.abs(stored - mean).max())
    plain_drift = float(np.abs(plain - mean).max())
    print(
        f"rgba32f {LONG_FRAMES} frames on {backend}: max |MF - float64 mean| {drift:.2e}; "
        f"plain float32 blend {plain_drift:.2e}"
    )
    assert np.array_equal(stored, acc)
    assert len(np.unique(total[..., 0])) > 2, "the IFs must vary"
    assert drift < COMPENSATED_BOUND
    assert 100 * drift < plain_drift < plain_drift_bound(LONG_FRAMES)


def test_compensated_accumulation_does_not_drift_over_65536_frames() -> None:
    """max |acc - float64 mean| of compensated_blend over 65 536 frames, against the plain blend.

    The formula the backends compute bit for bit (previous test), run where the backends cannot
    within the test budget (65 536 frames take 20 s on moderngl and 110 s on warp-cpu). Pixel
    groups see flips between two levels (edges), slow ramps (a penumbra converging) and white
    noise, all under 1. Each must stay within COMPENSATED_BOUND (2.7e-7, whatever n), and acc + r
    within COMPENSATED_BOUND - 2^-25 (the stored acc only adds its last rounding). Measured:
    stored 3.0e-8 (that last rounding), acc + r 3.5e-9. The plain float32 blend drifts almost
    linearly for slowly varying pixels (ramps 7.2e-4, flips 3.7e-4, noise 7.8e-6; bound
    plain_drift_bound(65536) = 9.8e-4, a quarter of an 8-bit step); a float32 sum as well.
    """
    frames, group = 65536, 128
    rng = np.random.default_rng(7)
    p = rng.uniform(0.0, 1.0, group)
    low = rng.uniform(0.0, 0.5, group).astype(np.float32)
    high = (low + rng.uniform(0.0, 0.5, group)).astype(np.float32)
    acc = residual = plain = naive = np.zeros((3, group), np.float32)
    total = np.zeros((3, group), np.float64)
    for i in range(frames):
        frame = np.stack(
            [
                np.where(rng.random(group) < p, high, low),
                (low + (high - low) * np.float32(i / frames)).astype(np.float32),
                rng.random(group, dtype=np.float32),
            ]
        )
        acc, residual = cv.compensated_blend(acc, residual, frame, 1.0 / (i + 1))
        plain = float32_blend(plain, frame, i)
        naive = naive + frame
        total += frame
    mean = total / frames
    drift = np.abs(acc - mean).max(axis=1)
    held = np.abs(acc.astype(np.float64) + residual - mean).max(axis=1)
    plain_drift = np.abs(plain - mean).max(axis=1)
    naive_drift = float(np.abs(naive / np.float32(frames) - mean).max())
    print(
        f"{frames} frames (flips, ramps, noise): compensated "
        f"{', '.join(f'{d:.2e}' for d in drift)} (acc + r {held.max():.2e}); plain blend "
        f"{', '.join(f'{d:.2e}' for d in plain_drift)}; float32 sum {naive_drift:.2e}"
    )
    assert np.all(drift < COMPENSATED_BOUND)
    assert np.all(held < COMPENSATED_BOUND - 2.0**-25)
    assert np.all(plain_drift < plain_drift_bound(frames))
    assert plain_drift[1] > 1000 * drift[1], "slow ramps show what compensation removes"


@pytest.mark.parametrize("fmt", ["rgba8", "rgba16f"])
def test_planner_limits_are_where_a_typical_update_rounds_away(fmt: str) -> None:
    """The last frame at which a 0.1 update still changes a value just below 1.0, simulated.

    resolvable_frames(fmt) says frames beyond it lose a TYPICAL_DIFFERENCE update: at frame
    index i the update is 0.1 / (i + 1), stored by the format's nearest rounding. For every
    stored value in [0.5, 1) (both directions), the update must change the stored value
    at n = limit frames (index limit - 1) and be lost at some value beyond it.
    """
    limit = resolvable_frames(fmt, "nearest")
    if fmt == "rgba8":
        values = np.arange(128, 255, dtype=np.float32) / np.float32(255.0)
    else:
        values = np.arange(0.5, 1.0, 2.0**-11, dtype=np.float32)

    def changes(i: int) -> np.ndarray:
        update = np.float32(TYPICAL_DIFFERENCE) * np.float32(1.0 / (i + 1))
        ups = cv.quantize(values + update, fmt) != values
        downs = cv.quantize(values - update, fmt) != values
        return ups & downs

    assert np.all(changes(limit - 1))
    assert not np.all(changes(limit))


def test_planner_never_warns_about_long_rgba32f_runs() -> None:
    """rgba32f does not stall or drift (previous tests): a million frames plan without a note."""
    pipeline = Pipeline.model_validate(
        boxes_pipeline(
            [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}],
            effects=[{"type": "ssao", "samples_per_frame": 1}],
            frames=1_000_000,
        )
    )
    assert resolvable_frames("rgba32f", "nearest") is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = make_plan(pipeline, prepare_scene(pipeline.scene))
    assert plan.frames == 1_000_000
    assert plan.notes == ()
