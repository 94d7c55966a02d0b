"""Accuracy study budgets: the Pareto front, combined settings within a time, and the flag."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mfpipe.accuracy import OFF, parse_seconds
from mfpipe.accuracy.budget import EXTRAPOLATE, MARGIN, error_at, search
from mfpipe.accuracy.pareto import candidates, front
from mfpipe.accuracy.report import Report
from tests.helpers import boxes_pipeline
from tests.mfpipe.accuracy.helpers import BOXES, EFFECTS

WRITTEN = {"kernel": "poisson", "format": "rgba32f nearest", "ssao_samples": "m=8"}
"""The settings of the synthetic study's pipeline as written."""


def row(sweep: str, setting: str, frames: int, rmse: float, frame_ms: float, **extra) -> dict:
    """One own-n effect-region row of the synthetic study (stack all, backend b)."""
    settings = " ".join(f"{k}={extra.get(k, v)}" for k, v in WRITTEN.items())
    base = {"backend": "b", "stack": "all", "mode": "own", "reference": "converged"}
    base.update(region="effect", truth="convergence", sweep=sweep, setting=setting)
    base.update(frames=frames, rmse=rmse, psnr=-20 * math.log10(rmse), ssim=0.0, share=0.5)
    base.update(settings=settings, setup_seconds=0.1, frame_relative=1.0, repeats=3)
    spread = extra.get("spread", 0.0)
    base.update(frame_ms_median=frame_ms, frame_ms_min=frame_ms - spread)
    base.update(frame_ms_max=frame_ms + spread, seconds=0.1 + frames * frame_ms / 1000)
    return base


def study(curves: dict[tuple[str, str], tuple[float, float, float]], floor: float) -> Report:
    """A report whose curves are rmse = a * n^-slope at n = 1, 4, 16, 64 for (sweep, setting)
    -> (a, slope, ms per frame); the as-written settings appear in every sweep."""
    rows = []
    for (sweep, setting), (a, slope, ms) in curves.items():
        extra = {sweep: setting} if setting != WRITTEN[sweep] else {}
        for n in (1, 4, 16, 64):
            rows.append(row(sweep, setting, n, a * n**-slope, ms, **extra))
    meta = {"as_written": {"all": " ".join(f"{k}={v}" for k, v in WRITTEN.items())}}
    meta["floors"] = [
        {
            "backend": "b",
            "stack": "all",
            "reference": "converged",
            "region": "effect",
            "sweep": "kernel",
            "setting": "poisson",
            "rmse": floor,
            "psnr": 0.0,
        }
    ]
    return Report(rows, meta)


CURVES = {
    ("kernel", "poisson"): (0.1, 0.5, 2.0),
    ("kernel", "halton"): (0.1, 0.75, 2.0),
    ("format", "rgba32f nearest"): (0.1, 0.5, 2.0),
    ("format", "rgba16f nearest"): (0.1, 0.5, 1.5),
    ("ssao_samples", "m=8"): (0.1, 0.5, 2.0),
    ("ssao_samples", "m=2"): (0.1, 0.5, 1.0),
}


def test_the_front_keeps_the_rows_no_other_beats() -> None:
    """The front keeps exactly the rows no other beats in both seconds and error; `off` rows
    and untimed rows are never candidates."""
    rng = np.random.default_rng(1)
    rows = [
        row("kernel", f"s{k}", 1, float(e), 1.0) | {"seconds": float(s)}
        for k, (s, e) in enumerate(rng.uniform(0.1, 1.0, (40, 2)))
    ]
    rows.append(row("kernel", OFF, 1, 1e-9, 1.0) | {"seconds": 0.0})
    rows.append(row("kernel", "untimed", 1, 1e-9, 1.0) | {"seconds": None})
    best = front(candidates(rows, "b", "all"))
    dominated = {
        r["setting"]
        for r in rows[:40]
        if any(o["seconds"] <= r["seconds"] and o["rmse"] < r["rmse"] for o in rows[:40])
    }
    assert {r["setting"] for r in best} == {r["setting"] for r in rows[:40]} - dominated


def test_errors_are_interpolated_in_log_log_and_extrapolated_with_the_last_slope() -> None:
    errors = {1: 0.1, 4: 0.05, 16: 0.025}
    assert error_at(errors, 4) == pytest.approx(0.05)
    assert error_at(errors, 2) == pytest.approx(0.1 * 2**-0.5)
    assert error_at(errors, 64) == pytest.approx(0.0125)
    assert error_at(errors, 0.5) == pytest.approx(0.1)


def test_the_budget_combines_the_marginals_and_the_best_n() -> None:
    """Squared errors add over the sweeps (each setting's difference from as written) and so
    do frame times: the prediction of every combination and n is that sum, n is the largest
    whose slowest frame fits budget / (1 + MARGIN) (no spread here) (at most EXTRAPOLATE times the
    largest measured n), and the answer is the lowest predicted error."""
    report = study(CURVES, floor=0.0)
    answer = search(report, "b", "all", 0.5)
    choice = answer.choice
    assert answer.candidates > 0 and choice is not None
    chosen = dict(choice.settings)
    assert chosen == {"kernel": "halton", "format": "rgba16f nearest", "ssao_samples": "m=2"}
    frame = (2.0 - 0.5 - 1.0) / 1000
    assert choice.frames == min(math.floor((0.5 / (1 + MARGIN) - 0.1) / frame), EXTRAPOLATE * 64)
    n = choice.frames  # format and m have the as-written errors: halton's alone remains
    assert choice.rmse == pytest.approx(0.1 * n**-0.75)
    assert choice.seconds == pytest.approx(0.1 + n * frame)
    assert search(report, "b", "all", 0.05).choice is None


def test_a_setting_with_a_worse_limit_pays_its_gap() -> None:
    """A setting's gap to the most accurate limit adds in squares: m=2, faster but with a
    large gap, loses to m=8 in the answer and its prediction carries the gap."""
    report = study(CURVES, floor=0.0)
    report.meta["limit_gaps"] = [
        {
            "backend": "b",
            "stack": "all",
            "sweep": "ssao_samples",
            "setting": "m=2",
            "region": "effect",
            "rmse": 0.05,
        }
    ]
    choice = search(report, "b", "all", 0.5).choice
    assert choice is not None and dict(choice.settings)["ssao_samples"] == "m=8"


def test_candidates_within_noise_are_named_and_the_simplest_is_chosen() -> None:
    """With a noise floor larger than what halton gains, the halton combinations cannot be told
    from the as-written kernel: they are named, and the answer changes fewer settings."""
    curves = {**CURVES, ("kernel", "halton"): (0.1, 0.52, 2.0)}
    curves.update({("format", "rgba16f nearest"): (0.1, 0.5, 2.0)})
    curves.update({("ssao_samples", "m=2"): (0.1, 0.5, 2.0)})
    answer = search(study(curves, floor=0.05), "b", "all", 0.5)
    assert answer.choice is not None and answer.choice.changed == 0
    assert any(dict(c.settings)["kernel"] == "halton" for c in answer.near)
    assert "within noise of it" in "\n".join(answer.lines())


def test_a_spread_frame_time_keeps_a_larger_margin() -> None:
    """The slowest predicted run fits budget / (1 + margin), the margin the frame time's spread
    (max - min over median) where that exceeds MARGIN: a noisier timing gets fewer frames."""
    report = study(CURVES, floor=0.0)
    steady = search(report, "b", "all", 0.5).choice
    for r in report.rows:  # every frame time spread by +-0.5 ms: (max - min) / median > MARGIN
        r.update(frame_ms_min=r["frame_ms_median"] - 0.5, frame_ms_max=r["frame_ms_median"] + 0.5)
    noisy = search(report, "b", "all", 0.5).choice
    assert steady is not None and noisy is not None and noisy.frames < steady.frames
    assert steady.span[1] <= 0.5 / (1 + MARGIN)
    spread = (noisy.span[1] - noisy.span[0]) / (noisy.seconds - 0.1)  # (max - min) / median
    assert spread > MARGIN and noisy.span[1] <= 0.5 / (1 + spread) + 1e-9


def test_a_check_that_overruns_steps_down_and_checks_again(monkeypatch) -> None:
    """A check render over the budget is reported, the search repeated within the budget
    shrunk by the overshoot, and the next choice (fewer frames) rendered; the one that fits is
    the answer, with its wall time against the budget."""
    from mfpipe.accuracy import budget

    walls = iter([0.8, 0.4])
    rendered = []

    def fake_render(answer, pipeline):
        rendered.append(answer.choice.frames)
        return next(walls), None

    monkeypatch.setattr(budget, "timed_render", fake_render)
    monkeypatch.setattr(budget, "check", lambda a, p, f, u, r: budget.Check(r[0], 0.01, 16))
    answer = budget.checked(study(CURVES, floor=0.0), "b", "all", 0.5, None, 8)  # type: ignore[arg-type]
    assert len(rendered) == 2 and rendered[1] < rendered[0]
    assert answer.check is not None and answer.check.seconds == 0.4
    assert [w for _, w in answer.overran] == [0.8]
    text = "\n".join(answer.lines())
    assert "stepped down from" in text and "took 0.800 s wall, over the 0.5 s budget" in text
    assert "checked: 0.400 s wall including set-up vs the 0.5 s budget (fits)" in text


def test_budget_times_parse() -> None:
    """2s, 500ms, 1.5 and 2m are times; nothing else is."""
    assert [parse_seconds(t) for t in ("2s", "500ms", "1.5", "2m")] == [2.0, 0.5, 1.5, 120.0]
    for bad in ("-2s", "0s", "fast", "inf"):
        with pytest.raises(Exception, match=r"budget|time"):
            parse_seconds(bad)


@pytest.mark.gl
@pytest.mark.warp
@pytest.mark.slow
def test_the_budget_command_names_a_setting_and_checks_it(tmp_path, capsys) -> None:
    """`mfpipe accuracy --budget` names one combined setting and n, renders it, and says how
    long it took (set-up included) and its error against the most accurate limit."""
    from mfpipe.cli import main

    spec = tmp_path / "aa.json"
    spec.write_text(json.dumps(boxes_pipeline(BOXES, effects=EFFECTS[:1])))
    argv = ["accuracy", str(spec), "--serial", "--backends", "moderngl", "--size", "32x24"]
    argv += ["--frames", "1,4", "--sweeps", "kernel", "--modes", "own", "--reference-frames"]
    code = main([*argv, "8", "--budget", "10s", "--out", str(tmp_path / "acc"), "-q"])
    lines = capsys.readouterr().out.splitlines()
    assert code == 0, lines
    assert lines[0].startswith("moderngl, antialiasing, within 10 s: kernel=")
    assert " n=16 " in lines[0]  # EXTRAPOLATE x the largest measured n: the budget is ample
    checked = next(x for x in lines if x.startswith("  checked: "))
    assert "(fits)" in checked and "against the most accurate limit (256 frames)" in checked


def test_a_bad_budget_names_the_flag(capsys) -> None:
    """--budget takes a positive time; anything else is refused by the flag."""
    from mfpipe.cli import main

    with pytest.raises(SystemExit):
        main(["accuracy", "--budget", "soon"])
    assert "argument --budget: 'soon' is not a time" in capsys.readouterr().err
