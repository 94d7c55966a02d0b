"""The timing phase: distinct configurations, interleaved repeats, calibration, the model."""

from __future__ import annotations

import itertools
import math

import pytest

from mfpipe.accuracy import OFF, plan_jobs, timing
from mfpipe.accuracy.timing import Config, Sample
from tests.mfpipe.accuracy.helpers import EFFECTS, pipeline

PLAIN = {"effects": [], "accumulation": {"format": "rgba32f", "rounding": "nearest"}}
"""What a fake configuration's data needs besides its name and cost."""


class FakeClock:
    """Measurements of fake configurations: each config's frame time is its `cost` times the
    machine's speed, which drifts by `drift` per measurement (the calibration's blocks around
    a measurement at the speed of that moment); the order they were taken in."""

    def __init__(self, drift: float = 0.0) -> None:
        self.drift, self.now, self.order = drift, 0.0, []

    def calibrator(self, config: Config) -> FakeCalibrator:
        return FakeCalibrator(self, config)

    def measure(self, config: Config, calibrate) -> Sample:
        self.now += 1.0
        self.order.append(config.data["name"])
        speed = 1.0 + self.drift * self.now
        frame = config.data["cost"] * speed
        around = calibrate()
        return Sample(
            setup=0.01 * config.data["cost"],
            frame=frame,
            logs=(math.log(frame / around),),
            block=8,
            at=self.now,
        )


class FakeCalibrator:
    """The calibration of a FakeClock: cost 1 at the clock's current speed."""

    def __init__(self, clock: FakeClock, config: Config) -> None:
        self.clock, self.config, self.setup, self.times = clock, config, 0.01, []

    def __call__(self) -> float:
        self.times.append(1.0 + self.clock.drift * self.clock.now)
        return self.times[-1]

    def __enter__(self) -> FakeCalibrator:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def faked(monkeypatch, clock: FakeClock) -> None:
    """The timing phase measuring with the clock's fakes."""
    monkeypatch.setattr(timing, "measure", clock.measure)
    monkeypatch.setattr(timing, "Calibrator", clock.calibrator)


def fakes(*costs: float) -> dict[str, Config]:
    configs = [Config("b", {"name": f"c{i}", "cost": c, **PLAIN}) for i, c in enumerate(costs)]
    return {c.key: c for c in configs}


def test_configurations_are_distinct_across_sweeps_and_frame_counts() -> None:
    """A variant that appears in several sweeps (the settings as written) and at several n is
    one configuration; every other variant is one too."""
    jobs = plan_jobs(pipeline([EFFECTS[0], EFFECTS[2]]), ["b"], (1, 4), ("kernel", "format"))
    configs = timing.configurations(jobs)
    variants = {(j.stack, j.sweep, j.setting) for j in jobs}
    assert len(configs) < len(variants)
    data = [c.data for c in configs.values()]
    assert all(a != b for a, b in itertools.combinations(data, 2))
    assert {Config(j.backend, j.data).key for j in jobs} == set(configs)


def test_rounds_are_interleaved_in_alternating_order(monkeypatch) -> None:
    """Every round measures every configuration once, every other round in reverse order,
    after one untimed measurement of the calibration (the first open of a second renderer)."""
    clock = FakeClock()
    faked(monkeypatch, clock)
    configs = fakes(1.0, 2.0, 3.0, 4.0, 5.0)
    cal = Config("b", {"name": "cal", "cost": 1.0, **PLAIN})
    result = timing.time_configurations(configs, cal, repeats=2)
    names = ["c0", "c1", "c2", "c3", "c4"]
    assert clock.order == ["cal", *names, *names[::-1]]
    assert {c["repeats"] for c in result.columns.values()} == {2}
    assert result.meta["configurations"] == 5 and result.meta["repeats"] == 2


def test_relative_times_cancel_the_machines_speed_changes(monkeypatch) -> None:
    """The machine's speed jumps between measurements (by up to 2x, as other processes come
    and go): seconds per frame spread, but every configuration's time relative to the
    calibration blocks around it stays its cost ratio, with no spread, and the ranking by it
    is the ranking by cost."""
    clock = FakeClock()
    speeds = iter([1.0, 1.9, 1.2, 2.0, 1.0, 1.5] * 4)
    original = clock.measure

    def jumping(config: Config, calibrate) -> Sample:
        clock.drift = next(speeds) - 1.0
        clock.now = 0.0  # measure adds one: speed = 1 + drift
        return original(config, calibrate)

    monkeypatch.setattr(timing, "measure", jumping)
    monkeypatch.setattr(timing, "Calibrator", clock.calibrator)
    configs = fakes(1.0, 2.0, 4.0, 8.0, 3.0, 0.5)
    cal = Config("b", {"name": "cal", "cost": 1.0, **PLAIN})
    columns = timing.time_configurations(configs, cal, repeats=3).columns
    for config in configs.values():
        got = columns[config.key]
        assert got["frame_relative"] == pytest.approx(config.data["cost"], rel=1e-9)
        assert got["frame_relative_min"] == pytest.approx(got["frame_relative_max"], rel=1e-9)
        assert got["frame_ms_max"] > got["frame_ms_min"]
    by_cost = sorted(configs, key=lambda k: configs[k].data["cost"])
    assert by_cost == sorted(configs, key=lambda k: columns[k]["frame_relative"])


def test_a_stop_request_ends_the_phase_between_measurements(monkeypatch) -> None:
    clock = FakeClock()
    faked(monkeypatch, clock)
    asked = iter([False, False, True])
    cal = Config("b", {"name": "cal", "cost": 1.0, **PLAIN})
    result = timing.time_configurations(fakes(1.0, 2.0, 3.0), cal, stop=lambda: next(asked))
    assert result.meta == {"interrupted": True} and result.columns == {}
    assert clock.order == ["cal", "c0", "c1"]  # the calibration's first measurement, two configs


def test_the_machine_is_marked_loaded_when_the_load_exceeds_the_cores(monkeypatch) -> None:
    loads = iter([(5.0, 0, 0), (1.0, 0, 0)])
    monkeypatch.setattr(timing.os, "getloadavg", lambda: next(loads))
    monkeypatch.setattr(timing.os, "cpu_count", lambda: 2)
    summary = timing.Machine().summary()
    assert summary["loaded"] and summary["cores"] == 2
    assert (summary["load_before"], summary["load_after"]) == (5.0, 1.0)
    loads = iter([(1.5, 0, 0), (1.9, 0, 0)])
    assert not timing.Machine().summary()["loaded"]


def test_rows_get_their_configurations_times_and_the_modelled_seconds() -> None:
    """seconds = setup_seconds + frames * frame_ms_median / 1000, the same configuration's
    columns on every row of it."""
    jobs = plan_jobs(pipeline([EFFECTS[0]]), ["b"], (1, 4), ("kernel",))
    configs = timing.configurations(jobs)
    columns = {
        key: {
            "setup_seconds": 0.2,
            "frame_ms_median": 10.0 + i,
            "frame_ms_min": 9.0,
            "frame_ms_max": 12.0 + i,
            "frame_relative": 1.0 + i,
            "repeats": 3,
        }
        for i, key in enumerate(configs)
    }
    rows = [
        {
            "backend": j.backend,
            "stack": j.stack,
            "sweep": j.sweep,
            "setting": j.setting,
            "frames": n,
            "seconds": None,
        }
        for j in jobs
        for n in j.frames
    ]
    timed = timing.with_times(rows, jobs, columns)
    for job, row in zip((j for j in jobs for _ in j.frames), timed, strict=True):
        own = columns[Config(job.backend, job.data).key]
        assert row["seconds"] == pytest.approx(0.2 + row["frames"] * own["frame_ms_median"] / 1000)
        assert row["frame_relative"] == own["frame_relative"]
    off = [r for r in timed if r["setting"] == OFF]
    assert off and all(r["frame_ms_median"] is not None for r in off)


def test_the_model_is_checked_against_full_runs(monkeypatch) -> None:
    """The fastest, median and slowest varying configurations are run in full; the check
    reports measured over modelled seconds."""
    jobs = plan_jobs(pipeline([EFFECTS[0]]), ["b"], (1, 4), ("kernel",))
    configs = timing.configurations(jobs)
    columns = {
        key: {"setup_seconds": 0.1, "frame_ms_median": float(10 * (i + 1))}
        for i, key in enumerate(configs)
    }
    monkeypatch.setattr(timing, "full_run", lambda config, frames: 0.2)
    checks = timing.model_check(configs, columns, 4)
    assert len(checks) == 3
    modelled = sorted(c["modelled_seconds"] for c in checks)
    assert modelled[0] == pytest.approx(0.1 + 4 * 0.01)
    assert all(c["ratio"] == pytest.approx(0.2 / c["modelled_seconds"]) for c in checks)


def test_paired_ratios_cancel_a_drift_between_calibration_blocks() -> None:
    """Blocks timed C, A, C, A, ..., C while the machine slows steadily (exponentially in
    time): each block over the geometric mean of the calibration blocks on either side is the
    configuration's cost ratio exactly, where fastest over fastest is not."""
    speed = [math.exp(0.2 * t) for t in range(9)]  # C at even t, A (cost 3) at odd t
    around, mine = speed[0::2], [3.0 * s for s in speed[1::2]]
    logs = timing.paired_logs(mine, around)
    assert len(logs) == len(mine) and all(v == pytest.approx(math.log(3.0)) for v in logs)
    assert min(mine) / min(around) != pytest.approx(3.0, rel=0.05)
    sample = Sample(0.0, 0.0, logs, 8, 0.0)
    assert sample.relative == pytest.approx(3.0)


def test_off_and_on_are_timed_the_same_way_between_calibration_blocks(backend: str) -> None:
    """A real measurement of `off` (an n = 1 plan, its frame restarted) and of the effect on:
    both time PAIRS blocks of frames after warming up, each between two blocks of the open
    calibration, and give a positive ratio to it."""
    jobs = plan_jobs(
        pipeline([EFFECTS[0]], output={"size": [32, 24], "path": "x.png"}),
        [backend],
        (1, 4),
        ("kernel",),
    )
    configs = timing.configurations(jobs)
    off = next(Config(j.backend, j.data) for j in jobs if j.setting == OFF)
    on = next(Config(j.backend, j.data) for j in jobs if j.setting == "poisson")
    cal = timing.calibration(off.data, backend)
    with timing.Calibrator(cal) as calibrator:
        for config in (off, on):
            before = len(calibrator.times)
            sample = timing.measure(configs[config.key], calibrator)
            assert len(calibrator.times) - before == timing.PAIRS + 1
            assert sample.frame > 0 and sample.setup > 0 and sample.relative > 0
            assert timing.MIN_BLOCK <= sample.block <= timing.MAX_BLOCK
