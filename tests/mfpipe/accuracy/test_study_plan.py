"""What a study renders against what: own limits, reference sizes, truths, floors, warnings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mfpipe import load, references
from mfpipe.accuracy import OFF, REFERENCE_FACTOR, accuracy, plan_jobs, stacks
from mfpipe.accuracy.report import Report
from mfpipe.scheduler import Renderer
from mfpipe_schemas import AntiAliasing
from tests.mfpipe.accuracy.helpers import EFFECTS, pick, pipeline

SMALL = {"size": [32, 24], "path": "x.png"}


def test_rows_are_measured_against_their_own_limit_with_16_times_their_n() -> None:
    """A limit-moving option (SSAO samples) has its own converged reference, of 16 times its
    sweep's largest n; the kernel and format do not move the limit and share the stack's, of
    16 times the study's largest n (the format sweep's extra counts included); `off` rows are
    measured against the stack; a limit-moving option's job also names the sweep's most
    accurate limit, for its limit gap."""
    p = pipeline([EFFECTS[2]])
    jobs = plan_jobs(
        p, ["b"], (1, 4), ("kernel", "format", "ssao_samples"), extra_frames={"format": (8,)}
    )
    stack = stacks(p)["ssao"]
    for job in jobs:
        ref = job.references[0]
        assert ref.kind == "converged"
        m = ref.data["effects"][0]["samples_per_frame"]
        if job.sweep == "ssao_samples" and job.setting not in (OFF, "m=8"):
            assert (
                m == job.data["effects"][0]["samples_per_frame"]
                and ref.frames == REFERENCE_FACTOR * 4
            )
            assert job.best[0].data["effects"][0]["samples_per_frame"] == 16
        else:
            assert ref.data == stack and ref.frames == REFERENCE_FACTOR * 8
    own = {j.frames for j in jobs if j.mode == "own" and j.sweep == "format"}
    assert (8,) in own and (8,) not in {j.frames for j in jobs if j.sweep == "ssao_samples"}
    assert not any(j.best for j in jobs if j.sweep != "ssao_samples" or j.setting == OFF)


@pytest.mark.parametrize(("intensity", "same"), [(1.0, True), (1.5, False)])
def test_ssao_samples_move_the_limit_only_where_ao_clamps(
    backend: str, intensity: float, same: bool
) -> None:
    """m = 2 over 64 frames and m = 8 over 16 hold the same 128 spiral samples, grouped into
    frames differently: at intensity 1 a frame's ao is linear in its directions and the two
    images are one (within float rounding), so every m shares the stack's limit; at 1.5 the
    clamp at 0 makes the grouping count, and m has limits of its own."""
    images = []
    for m, frames in ((2, 64), (8, 16)):
        effect = {**EFFECTS[2], "samples_per_frame": m, "intensity": intensity}
        with Renderer(pipeline([effect], output=SMALL), backend, frames=frames) as r:
            r.run()
            images.append(r.image().astype(np.float64))
    difference = np.abs(images[0] - images[1]).max()
    assert difference < 1e-5 if same else difference > 1e-2
    assert images[0][..., :3].min() < 0.9 * images[0][..., :3].max(), "SSAO darkens something"
    data = pipeline([{**EFFECTS[2], "intensity": intensity}])
    jobs = plan_jobs(data, ["b"], (1, 4), ("ssao_samples",), costlier=False)
    limits = {j.references[0].key for j in jobs}
    assert (len(limits) == 1) == same
    assert ("m=16" in {j.setting for j in jobs}) == same, "costlier m: only where it moves it"


def test_the_default_study_sweeps_limit_options_up_to_as_written_and_prefixes_the_kernel() -> None:
    """Without costlier (the default study) SSAO samples go up to the pipeline's own m = 8, so
    the most accurate limit is the stack's own reference (one render, shared); `prefix` jobs
    only in the sweeps named by prefixed; with costlier every option is swept."""
    p = pipeline([EFFECTS[0], EFFECTS[2]])  # stacks antialiasing, ssao and all
    sweeps = ("kernel", "format", "ssao_samples")
    jobs = plan_jobs(p, ["b"], (1, 4), sweeps, costlier=False, prefixed=("kernel",))
    ssao = [j for j in jobs if j.stack == "ssao"]
    assert {j.setting for j in ssao if j.sweep == "ssao_samples"} == {"m=2", "m=4", "m=8", OFF}
    main = next(j.references[0] for j in ssao if j.sweep == "format")
    assert {j.best[0].key for j in ssao if j.best} == {main.key}
    assert {j.sweep for j in jobs if j.mode == "prefix"} <= {"kernel"}
    assert any(j.mode == "prefix" for j in jobs)
    every = plan_jobs(p, ["b"], (1, 4), sweeps)
    assert "m=16" in {j.setting for j in every}
    assert {j.sweep for j in every if j.mode == "prefix"} == set(sweeps)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Report:
    """A small study (AA and SSAO, 32x24, n = 1 and 4, kernel and format sweeps, one timing
    round) in a reference cache of its own."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("MFPIPE_CACHE", str(tmp_path_factory.mktemp("cache")))
        p = pipeline([EFFECTS[0], EFFECTS[2]], output=SMALL)
        return accuracy(
            p,
            ["moderngl"],
            frames=(1, 4),
            sweeps=("kernel", "format"),
            reference_frames=16,
            repeats=1,
            size=(32, 24),
        )


@pytest.mark.gl
@pytest.mark.warp
def test_identical_jobs_run_once_and_keep_their_labels(study: Report) -> None:
    """The settings as written appear in the kernel and the format sweep: they ran once, and
    both sweeps have the same rows under their own labels, with one timing."""
    assert study.meta["ran"] < study.meta["jobs"]
    kernel = AntiAliasing().kernel.type  # the stack's kernel as written: AA's default
    as_written = pick(study.rows, stack="all", sweep="kernel", setting=kernel, mode="own")
    again = pick(study.rows, stack="all", sweep="format", setting="rgba32f nearest", mode="own")
    strip = ("sweep", "setting")
    assert as_written and [{k: v for k, v in r.items() if k not in strip} for r in as_written] == [
        {k: v for k, v in r.items() if k not in strip} for r in again
    ]


def test_every_row_is_timed_and_says_its_truth(study: Report) -> None:
    """Every row has its configuration's timing and seconds modelled from it; the truth is
    convergence but against the ray-traced image of a stack with SSAO (bias)."""
    for r in study.rows:
        assert r["repeats"] == 1 and r["frame_ms_median"] > 0
        assert r["seconds"] == pytest.approx(
            r["setup_seconds"] + r["frames"] * r["frame_ms_median"] / 1000
        )
        biased = r["reference"] == "raytraced" and r["stack"] != "antialiasing"
        assert r["truth"] == ("bias" if biased else "convergence")
    assert set(study.meta["timing"]["backends"]) == {"moderngl"}


@pytest.mark.gl
def test_noise_floors_are_the_half_difference_of_two_seeds(study: Report) -> None:
    """The floor of a stack's converged reference is the RMS of half the difference of its two
    seeds' renders (each of half the frames), on the whole image."""
    (floor,) = [
        f
        for f in study.meta["floors"]
        if (f["stack"], f["sweep"], f["setting"], f["reference"], f["region"])
        == ("antialiasing", "kernel", "poisson", "converged", "image")
    ]
    data = stacks(load(pipeline([EFFECTS[0], EFFECTS[2]], output=SMALL)))["antialiasing"]
    a = references.converged(load(data), "moderngl", 8)
    b = references.converged(load(data), "moderngl", 8, seed=1)
    half = (a[..., :3].astype(np.float64) - b[..., :3]) / 2
    assert floor["rmse"] == pytest.approx(math.sqrt(np.mean(half**2)), rel=1e-5)
    assert 0 < floor["rmse"] < 0.05


def _ray_traced_rows(effect: dict) -> list[dict]:
    """Effect-region rows against the ray-traced reference of a tiny AA + SSAO study."""
    p = pipeline([EFFECTS[0], effect], output=SMALL)
    report = accuracy(
        p, ["moderngl"], frames=(4,), sweeps=(), reference_frames=8, repeats=1, size=(32, 24)
    )
    return pick(report.rows, reference="raytraced", region="effect", mode="own")


@pytest.mark.gl
@pytest.mark.warp
def test_ssao_is_measured_for_bias_against_ray_traced_ao_of_its_radius() -> None:
    """SSAO's ray-traced reference (world-space obscurance over its radius, falloff and
    intensity) is another quantity's model: its stacks' rows against it are `bias` rows, AA's
    stay `convergence`; the bias moves when SSAO's radius or intensity moves."""
    rows = _ray_traced_rows(EFFECTS[2])
    truths = {r["stack"]: r["truth"] for r in rows}
    assert truths == {"antialiasing": "convergence", "ssao": "bias", "all": "bias"}
    bias = {r["stack"]: r["rmse"] for r in rows if r["truth"] == "bias"}
    wider = {r["stack"]: r["rmse"] for r in _ray_traced_rows({**EFFECTS[2], "radius": 1.2})}
    stronger = {r["stack"]: r["rmse"] for r in _ray_traced_rows({**EFFECTS[2], "intensity": 3})}
    assert abs(wider["ssao"] - bias["ssao"]) > 1e-3
    assert abs(stronger["ssao"] - bias["ssao"]) > 1e-3


@pytest.mark.gl
@pytest.mark.warp
def test_the_planners_warnings_reach_the_report(tmp_path) -> None:
    """rgba8 with nearest rounding stops resolving frames after 50: at n = 64 the planner says
    so, and the report lists the warning with the jobs that gave it."""
    p = pipeline([EFFECTS[0]], output=SMALL)
    report = accuracy(
        p,
        ["moderngl"],
        frames=(64,),
        sweeps=("format",),
        modes=("own",),
        reference_frames=64,
        repeats=1,
        size=(32, 24),
    )
    found = {m: jobs for m, jobs in report.meta["warnings"].items() if "rgba8 with nearest" in m}
    assert len(found) == 1
    (jobs,) = found.values()
    assert jobs == ["moderngl antialiasing format rgba8 nearest own n=64"]
    assert "planner warnings:" in report.table()


def test_the_target_frame_count_is_the_one_after_which_it_stays_met() -> None:
    """n@40dB is the first n after which the PSNR stays at or above the target: a later fall
    below it moves the crossing on, or clears it."""

    def curve(psnrs: list[float]) -> Report:
        base = {
            "backend": "b",
            "stack": "s",
            "sweep": "w",
            "setting": "x",
            "mode": "own",
            "reference": "converged",
            "region": "effect",
            "seconds": 1.0,
        }
        return Report([{**base, "frames": 2**i, "psnr": p} for i, p in enumerate(psnrs)])

    assert curve([31.5, 45.4, 48.3, 39.0]).reached()[0]["frames"] is None
    assert curve([31.5, 45.4, 39.0, 41.0]).reached()[0]["frames"] == 8
    assert curve([41.0, 45.0]).reached()[0]["frames"] == 1
