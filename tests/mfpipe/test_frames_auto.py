"""`frames: auto` (issues 14, 25): the run stops once two checks in a row estimate, from the
frames themselves (mfpipe.convergence), an error under target / margin; it samples with
progressive pmj02 kernels; the estimate is within a factor of two of the true RMSE against a
converged reference on a test scene, and the true error at the stop is within the target, on
every backend."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import mfpipe
from mfpipe import metrics
from mfpipe.cli import main
from mfpipe.convergence import AUTO_KERNEL, CONSECUTIVE, MARGIN, StopRule
from mfpipe.errors import PipelineError
from mfpipe.imageio import read_image
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from mfpipe_kernels import square_kernel
from tests.helpers import TWO_BOXES, boxes_pipeline, require_available

BOXES = [
    *TWO_BOXES,
    {"x": 0.3, "y": 1.8, "width": 2, "depth": 0.8, "height": 0.5, "color": "#7570b3"},
]
EFFECTS = [
    {"type": "antialiasing"},
    {"type": "depth_of_field", "coc": 0.02},
    {"type": "ssao", "radius": 0.5, "samples_per_frame": 2},
    {"type": "soft_shadows", "map_size": 256},
]
FACTOR = 2.0
"""The estimate is within this factor of the true RMSE (measured here: 0.7 to 1.6)."""


def pipeline(frames: object = "auto", **convergence: object) -> dict:
    """The test scene with all four effects and a 4-degree light at 64 x 48."""
    top: dict = {"frames": frames}
    if convergence:
        top["convergence"] = convergence
    return boxes_pipeline(BOXES, effects=EFFECTS, scene={"light": {"angular_radius": 4}}, **top)


@pytest.fixture(scope="module")
def references() -> dict[str, np.ndarray]:
    """The converged multi-frame (512 frames, own n, rgba32f) per backend, made on demand."""
    return {}


def reference(references: dict[str, np.ndarray], backend: str) -> np.ndarray:
    if backend not in references:
        references[backend] = mfpipe.render(pipeline(512), backend=backend).image
    return references[backend]


def test_stops_once_two_checks_are_under_target_over_the_margin(
    backend: str, references: dict
) -> None:
    """Target 0.01: it stops before the cap at a check (a multiple of check_every, at least
    min_frames) where this and the previous estimate are under target / MARGIN, and at no
    earlier check; the true error there is within the target, and the estimate within FACTOR
    of it."""
    result = mfpipe.render(
        pipeline(target_error=0.01, max_frames=256, min_frames=16, check_every=8),
        backend=backend,
    )
    rule = result.stop_rule
    assert rule is not None and result.plan.frames == 256
    assert 16 <= result.frames < 256 and result.frames % 8 == 0
    assert [e.frame for e in rule.estimates] == list(range(16, result.frames + 1, 8))
    values = [e.rmse for e in rule.estimates]
    under = [v < 0.01 / MARGIN for v in values]
    assert all(under[-CONSECUTIVE:])
    assert not any(all(under[i - CONSECUTIVE + 1 : i + 1]) for i in range(1, len(under) - 1))
    true = metrics.rmse(result.image, reference(references, backend))
    assert true <= 0.01, true
    assert true / FACTOR <= values[-1] <= true * FACTOR, true
    meta = result.metadata()
    assert meta["frames"] == str(result.frames) and meta["frames_planned"] == "256"
    assert float(meta["frames_auto_estimate"]) == pytest.approx(values[-1], 1e-5)


def test_estimate_tracks_the_true_error(backend: str, references: dict) -> None:
    """With a target it never reaches, the estimate at every check from 16 to 64 frames is
    within FACTOR of the RMSE against the converged reference."""
    ratios = []
    with mfpipe.Renderer(
        pipeline(target_error=1e-9, max_frames=64, min_frames=16, check_every=16),
        backend=backend,
    ) as renderer:
        while not renderer.done:
            renderer.step(16)
            estimate = renderer.stop_rule.estimates[-1]
            assert estimate.frame == renderer.frame
            true = metrics.rmse(renderer.image(), reference(references, backend))
            ratios.append(estimate.rmse / true)
        assert renderer.frame == 64
    assert len(ratios) == 4
    assert all(1 / FACTOR <= r <= FACTOR for r in ratios), ratios


def test_the_estimate_is_half_the_rms_of_the_half_means() -> None:
    """StopRule on synthetic frames: the formula, the checks it makes, its stop rule (the last
    CONSECUTIVE estimates under target / margin) and its reset."""
    rule = StopRule(target=0.1, min_frames=4, check_every=4, cap=10)
    rng = np.random.default_rng(1)
    frames = rng.normal(0.5, 0.2, (8, 3, 5, 4)).astype(np.float32)
    for i, frame in enumerate(frames[:6]):
        rule.add(i, frame)
    even = frames[0:6:2, ..., :3].astype(np.float64).mean(0)
    odd = frames[1:6:2, ..., :3].astype(np.float64).mean(0)
    assert rule.estimate(6) == pytest.approx(0.5 * np.sqrt(np.mean((even - odd) ** 2)))
    assert [f for f in range(12) if rule.due(f)] == [4, 8, 10]
    with pytest.raises(ValueError, match="even number"):
        rule.estimate(5)
    limit = 0.1 / MARGIN
    assert not rule.stops([limit * 0.5])  # one check is not enough
    assert not rule.stops([limit * 0.5, limit * 1.01])
    assert rule.stops([1.0, limit * 0.99, limit * 0.5])
    rule.reset()
    assert rule.estimates == [] and rule.metadata() == {"frames_auto_target": "0.1"}


def test_auto_is_planned_for_the_cap_with_progressive_kernels_and_a_note() -> None:
    """The kernels are those of n = max_frames, of AUTO_KERNEL (pmj02 in generated order, the
    pipeline's seeds kept) whatever the pipeline names, and the plan says how the run stops."""
    data = pipeline(max_frames=128)
    data["effects"][0]["kernel"] = {"type": "grid", "seed": 3}
    loaded = mfpipe.load(data)
    plan = make_plan(loaded, prepare_scene(loaded.scene))
    kind, order = AUTO_KERNEL["type"], AUTO_KERNEL["order"]
    offsets = 2.0 * square_kernel(kind, 128, 3, order, 0) / np.array(loaded.output.size)
    np.testing.assert_allclose(plan.samples["clip_offset"], offsets, rtol=0, atol=1e-15)
    assert plan.frames == 128
    assert any(n.startswith("frames: auto: stops once 2 checks in a row") for n in plan.notes)
    fixed = make_plan(mfpipe.load({**data, "frames": 128}), prepare_scene(loaded.scene))
    assert not np.allclose(fixed.samples["clip_offset"], plan.samples["clip_offset"])


@pytest.mark.parametrize(
    ("convergence", "message"),
    [
        ({"check_every": 3}, "convergence.check_every: Input should be a multiple of 2"),
        ({"min_frames": 64, "max_frames": 32}, "min_frames (64) must not exceed max_frames"),
        ({"target_error": 0}, "convergence.target_error: Input should be greater than 0"),
        ({"max_frames": 1}, "convergence.max_frames: Input should be greater than or equal"),
    ],
)
def test_bad_settings_are_clear_errors(convergence: dict, message: str) -> None:
    with pytest.raises(PipelineError, match=re.escape(message)):
        mfpipe.load(pipeline(**convergence))


def test_frames_is_a_count_or_auto() -> None:
    for bad, message in ((0, "greater than or equal to 1"), ("many", "a frame count or 'auto'")):
        with pytest.raises(PipelineError, match=message):
            mfpipe.load(pipeline(bad))


def test_render_frames_auto_on_the_command_line(backend: str, tmp_path, capsys) -> None:
    """`--frames auto` stops by the estimate, says so, and records it in the image."""
    path = tmp_path / "p.json"
    data = pipeline(64)  # a frame count in the file; --frames auto overrides it
    data["convergence"] = {"target_error": 0.02, "max_frames": 64, "min_frames": 8}
    path.write_text(json.dumps(data))
    out = tmp_path / "auto.exr"
    code = main(["render", str(path), "--frames", "auto", "--backend", backend, "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "frames: auto: estimated RMSE" in err and "under the target 0.02" in err
    _, meta = read_image(out)
    assert int(meta["frames"]) < 64 and float(meta["frames_auto_estimate"]) < 0.02


@pytest.mark.gl
@pytest.mark.warp
def test_an_agreement_check_follows_an_auto_run(backend: str) -> None:
    """The second backend plans the same shuffled samples and is stepped to where the run
    stopped (it never stops by itself): it agrees there."""
    result = mfpipe.render(
        pipeline(target_error=0.01, max_frames=256, min_frames=16),
        backend=backend,
        check_agreement=True,
    )
    report = result.agreement
    assert result.frames < 256 and [c.frame for c in report.checkpoints] == [result.frames]
    assert report.passed and report.checkpoints[0].max_abs < 1e-6


@pytest.mark.gl
@pytest.mark.warp
def test_compare_runs_an_auto_pipeline_to_its_cap() -> None:
    """`mfpipe compare` renders the same frames on each backend: all max_frames of them."""
    from mfpipe.compare import compare

    require_available("moderngl", "warp")
    data = pipeline(target_error=0.5, max_frames=24, min_frames=8)  # stops at 16: two checks
    result = compare(data)
    assert result.checkpoints[-1] == 24 and result.passed
    with mfpipe.Renderer(data, backend="moderngl", stop_early=False) as renderer:
        renderer.run()
        assert renderer.frame == 24
        assert np.array_equal(result.images["moderngl"][24], renderer.image())
    assert mfpipe.render(data, backend="moderngl").frames == 16
