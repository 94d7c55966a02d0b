"""What accuracy costs in time: error against references per frame count, and the time taken.

For each effect stack (each effect alone, and all together), each backend and each option that
trades accuracy for time (kernel type, accumulation format, SSAO samples per frame, shadow map
size, and `off`), own-n multi-frames (kernels built for each n) and prefixes of the largest n
are compared with references on the whole image and on the effect region: the converged limit
of the same estimator (`truth` convergence), the independent ray-traced one, and a bias
reference where the effects' rules declare one. Then, apart, every distinct configuration is
timed (mfpipe.accuracy.timing). One module per job: variants (what is rendered), jobs (one
render and its rows), regions, runner (serial or Dask, resumable), timing, pareto (front),
budget (combined settings within a time), report (table, CSV, JSON, plots), options (checks).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from mfpipe.accuracy.budget import BudgetAnswer, budget_answers
from mfpipe.accuracy.jobs import COLUMNS, MODES, REFERENCE_FACTOR, Job, plan_jobs
from mfpipe.accuracy.options import StudyError, study_modes, study_sweeps
from mfpipe.accuracy.pareto import parse_seconds
from mfpipe.accuracy.regions import THRESHOLD
from mfpipe.accuracy.report import TARGET_PSNR, Report, write_report
from mfpipe.accuracy.runner import Interrupted, run_jobs
from mfpipe.accuracy.timing import (
    REPEATS,
    calibration,
    configurations,
    model_check,
    time_configurations,
    with_times,
)
from mfpipe.accuracy.variants import (
    ALL,
    OFF,
    SWEEPS,
    at_size,
    reference_data,
    settings,
    stacks,
    variants,
)
from mfpipe.cluster import check_scheduler
from mfpipe.loader import load
from mfpipe.stop_signals import StopRequests
from mfpipe_schemas import Pipeline


@dataclass(frozen=True)
class Size:
    """How big a study is: output size, frame counts (and a sweep's extra ones, on the first
    extra_stacks stacks or on all), reference frames (None: REFERENCE_FACTOR times the largest
    n), whether every backend is measured, whether limit-moving options costlier than the
    pipeline as written are swept (variants.options), and the sweeps with `prefix` jobs (None:
    every sweep)."""

    size: tuple[int, int]
    frames: tuple[int, ...]
    reference_frames: int | None
    every_backend: bool
    extra_frames: dict[str, tuple[int, ...]] = field(default_factory=dict)
    extra_stacks: int | None = None
    costlier: bool = True
    prefixed: tuple[str, ...] | None = None


DEFAULT = Size(
    (128, 72),
    (1, 2, 4, 8, 16, 32, 64, 128),
    None,
    False,
    {"format": (512,)},
    1,
    costlier=False,
    prefixed=("kernel",),
)
"""`mfpipe accuracy`: small enough to finish in 3 minutes on two cores, on the first backend;
the format sweep of the first stack (the first effect alone) goes on to n = 512, where the 8-
and 16-bit formats stop resolving frames (on every stack its 16 x 512-frame references would
cost more than the rest of the study); options that move the limit (shadow maps, SSAO samples
above intensity 1) up to the pipeline's own (a costlier one's references would cost more than
its rows); stopping early (`prefix`) on the kernel sweep, whose kernels are what a prefix is
read from."""
FULL = Size((320, 180), (1, 2, 4, 8, 16, 32, 64, 128, 256), None, True, {"format": (1024,)})
"""`mfpipe accuracy --full`: frame counts up to 256 (1024 for the format sweep), on every
backend, every option of every sweep, stopping early on every sweep."""


def accuracy(
    pipeline: Pipeline | dict | str,
    backends: list[str] | None = None,
    frames: tuple[int, ...] = DEFAULT.frames,
    sweeps: tuple[str, ...] = SWEEPS,
    modes: tuple[str, ...] = MODES,
    reference_frames: int | None = None,
    use_cache: bool = True,
    out: Path | None = None,
    serial: bool = True,
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = None,
    size: tuple[int, int] | None = None,
    extra_frames: dict[str, tuple[int, ...]] | None = None,
    extra_stacks: int | None = None,
    repeats: int = REPEATS,
    costlier: bool = DEFAULT.costlier,
    prefixed: tuple[str, ...] | None = DEFAULT.prefixed,
) -> Report:
    """Run a study of the pipeline (at size, when given) and return its report; jobs already in
    out/jobs are not run again, then every distinct configuration is timed `repeats` times
    (costlier, prefixed: see Size).
    SIGINT or SIGTERM raises Interrupted with the report of the rows so far."""
    written = load(pipeline)
    base = at_size(written, size)
    names = backends or base.backends
    planned = (reference_frames, THRESHOLD, extra_frames, extra_stacks, costlier, prefixed)
    jobs = plan_jobs(base, names, frames, sweeps, modes, *planned)
    meta = {
        **_scaled(written, base),
        "backends": names,
        "frames": sorted(set(frames)),
        "extra_frames": {k: list(v) for k, v in (extra_frames or {}).items()},
        "extra_stacks": extra_stacks,
        "sweeps": list(sweeps),
        "costlier": costlier,
        "prefixed": None if prefixed is None else list(prefixed),
        "modes": list(modes),
        "reference_frames": sorted({r.frames for j in jobs for r in j.references if r.frames}),
        "region_threshold": THRESHOLD,
        "jobs": len(jobs),
        "as_written": {name: settings(data) for name, data in stacks(base).items()},
    }
    started = time.perf_counter()
    try:
        outcome = run_jobs(jobs, out, use_cache, serial, workers, scheduler, progress)
    except Interrupted as stop:
        report = Report(stop.rows, {**meta, "interrupted": True})
        raise Interrupted(stop.rows, report, stop.signum) from None
    meta.update(ran=outcome.ran, cached=outcome.cached, warnings=outcome.warnings)
    meta.update(floors=_unique(outcome.floors), limit_gaps=_unique(outcome.gaps))
    timed = time.perf_counter()
    rows, timing = _timed(jobs, base, names, outcome.rows, repeats, progress, max(frames))
    now = time.perf_counter()
    meta["walls"] = {"jobs": timed - started, "timing": now - timed}  # references in jobs
    if timing.get("interrupted"):
        report = Report(rows, {**meta, "interrupted": True})
        raise Interrupted(rows, report, timing["signum"])
    return Report(rows, {**meta, "timing": timing})


def _scaled(written: Pipeline, base: Pipeline) -> dict[str, object]:
    """The study's size, the pipeline's, and 'effect.field' -> [as written, as studied] for
    each field at_size scaled (the report's meta)."""
    scaled = {}
    for a, b in zip(written.model_dump()["effects"], base.model_dump()["effects"], strict=True):
        scaled.update({f"{a['type']}.{k}": [a[k], b[k]] for k in a if a[k] != b[k]})
    sizes = {"size": list(base.output.size), "as_written_size": list(written.output.size)}
    return {**sizes, "scaled": scaled}


def _unique(entries: list[dict]) -> list[dict]:
    """Floors or gaps once each (every job of a curve gives the same ones)."""
    return list({json.dumps(e, sort_keys=True): e for e in entries}.values())


def _timed(
    jobs: list[Job],
    base: Pipeline,
    backends: list[str],
    rows: list[dict],
    repeats: int,
    progress: Callable[[str], None] | None,
    check_frames: int,
) -> tuple[list[dict], dict]:
    """The timing phase (after the jobs, nothing else running): the rows with their timing
    columns, and what the phase measured (with full runs of up to check_frames frames against
    the model); a stop signal ends it after the measurement in progress (meta "interrupted",
    rows untimed)."""
    configs = configurations(jobs)
    if progress:
        progress(f"accuracy: timing {len(configs)} configurations, {repeats} rounds")
    columns: dict[str, dict] = {}
    meta: dict = {"backends": {}}
    with StopRequests() as stop:
        stop.deferred = True
        for backend in backends:
            mine = {k: c for k, c in configs.items() if c.backend == backend}
            cal = calibration(base.model_dump(), backend)
            timings = time_configurations(mine, cal, repeats, lambda: stop.signum is not None)
            if timings.meta.get("interrupted"):
                return rows, {"interrupted": True, "signum": stop.signum}
            checked = model_check(mine, timings.columns, check_frames)
            columns.update(timings.columns)
            meta["backends"][backend] = {**timings.meta, "model_check": checked}
    return with_times(rows, jobs, columns), meta


__all__ = [
    "ALL",
    "COLUMNS",
    "DEFAULT",
    "FULL",
    "MODES",
    "OFF",
    "REFERENCE_FACTOR",
    "SWEEPS",
    "TARGET_PSNR",
    "THRESHOLD",
    "BudgetAnswer",
    "Interrupted",
    "Job",
    "Report",
    "Size",
    "StudyError",
    "accuracy",
    "budget_answers",
    "check_scheduler",
    "parse_seconds",
    "plan_jobs",
    "reference_data",
    "run_jobs",
    "stacks",
    "study_modes",
    "study_sweeps",
    "variants",
    "write_report",
]
