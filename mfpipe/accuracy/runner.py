"""Running a study's jobs: in-process or on Dask distributed, resumable, with an ETA.

Jobs are independent, so they run on a Dask cluster: a LocalCluster of processes with one
thread each by default (moderngl's EGL context belongs to its process, so every task creates
its Renderers itself), or the scheduler at an address for a real cluster. Each reference image
is one task that the jobs needing it wait for. A finished job's rows go to OUT/jobs/<hash>.json
at once, so a study that is interrupted resumes where it stopped; rows come back in job order,
whatever order the jobs finished in, so every run of a study gives the same rows. Jobs that
differ only in their labels (the settings as written appear in every sweep) run once.
"""

from __future__ import annotations

import contextlib
import json
import signal
import time
from collections.abc import Callable, Generator
from dataclasses import dataclass, field
from pathlib import Path

from mfpipe import cluster
from mfpipe.accuracy.jobs import Job, JobResult, Reference, make_reference, run_job
from mfpipe.accuracy.report import Report
from mfpipe.imageio import atomic_path
from mfpipe.stop_signals import Interrupted as StoppedAtOnce
from mfpipe.stop_signals import StopRequests


class Interrupted(Exception):
    """The study was stopped (SIGINT or SIGTERM, signum); rows holds the rows of the jobs
    finished so far (and report, where the caller made one of them)."""

    def __init__(
        self, rows: list[dict], report: Report | None = None, signum: int = signal.SIGINT
    ) -> None:
        super().__init__(f"interrupted with {len(rows)} rows")
        self.rows, self.report, self.signum = rows, report, signum

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process the signal ended."""
        return 128 + self.signum


@dataclass
class Outcome:
    """The rows of a study in job order, how many jobs ran now and came from the cache, the
    planner's warnings (message -> the jobs that gave it) and the references' noise floors."""

    rows: list[dict] = field(default_factory=list)
    ran: int = 0
    cached: int = 0
    warnings: dict[str, list[str]] = field(default_factory=dict)
    floors: list[dict] = field(default_factory=list)
    gaps: list[dict] = field(default_factory=list)


def _minutes(seconds: float) -> str:
    """12.3 -> '12s', 75 -> '1m15s'."""
    seconds = round(seconds)
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


EVERY = 2.0
"""Seconds between progress lines (and one for the last job)."""


class Progress:
    """Progress lines with elapsed time and an ETA from the mean time per finished job."""

    def __init__(self, total: int, cached: int, say: Callable[[str], None] | None) -> None:
        self.total, self.cached, self.done, self.say = total, cached, 0, say
        self.started = self.said = time.perf_counter()
        if say:
            say(f"accuracy: {total + cached} jobs, {cached} done before (OUT/jobs), {total} to run")

    def tick(self, job: Job) -> None:
        """One more job finished."""
        self.done += 1
        now = time.perf_counter()
        if not self.say or (now - self.said < EVERY and self.done < self.total):
            return
        self.said = now
        elapsed = now - self.started
        eta = elapsed / self.done * (self.total - self.done)
        self.say(
            f"accuracy: {self.done}/{self.total} {_minutes(elapsed)} elapsed, "
            f"eta {_minutes(eta)}: {job.label}"
        )


class JobCache:
    """Rows of finished jobs, one JSON file per job under folder/jobs (nothing kept when None)."""

    def __init__(self, folder: Path | None) -> None:
        self.folder = None if folder is None else Path(folder) / "jobs"

    def get(self, job: Job) -> JobResult | None:
        """The job's cached result, or None."""
        if self.folder is None:
            return None
        path = self.folder / f"{job.key}.json"
        if not path.exists():
            return None
        data = json.loads(path.read_text())
        return JobResult(data["rows"], data["warnings"], data["floors"], data["gaps"])

    def put(self, job: Job, result: JobResult) -> None:
        """Keep the job's result (atomically: an interrupted write leaves no file)."""
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        kept = {"job": job.label, "rows": result.rows}
        kept.update(warnings=result.warnings, floors=result.floors, gaps=result.gaps)
        with atomic_path(self.folder / f"{job.key}.json") as tmp:
            tmp.write_text(json.dumps(kept))


def _serial(jobs: list[Job], use_cache: bool) -> Generator[tuple[Job, JobResult], None, None]:
    """Run the jobs one after the other in this process, each reference made once."""
    images: dict[str, object] = {}

    def image(ref: Reference):
        if ref.key not in images:
            images[ref.key] = make_reference(ref, use_cache)
        return images[ref.key]

    for job in jobs:
        refs, region = [image(r) for r in job.references], [image(r) for r in job.region]
        yield job, run_job(job, refs, region, [image(r) for r in job.best])


def _distributed(
    jobs: list[Job], use_cache: bool, workers: int, scheduler: str | None
) -> Generator[tuple[Job, JobResult], None, None]:
    """Run the jobs on Dask (the scheduler named, mfpipe.cluster, else a LocalCluster of
    `workers` one-thread processes); yield each job with its rows as it finishes."""
    from dask.distributed import as_completed

    with cluster.client(scheduler or f"local:{workers}") as client:
        refs = {}
        for job in jobs:
            for ref in (*job.references, *job.region, *job.best):
                if ref.key not in refs:
                    refs[ref.key] = client.submit(
                        make_reference, ref, use_cache, key=f"reference-{ref.key}", pure=False
                    )
        futures = {
            client.submit(
                run_job,
                job,
                [refs[r.key] for r in job.references],
                [refs[r.key] for r in job.region],
                [refs[r.key] for r in job.best],
                key=f"job-{job.key}",
                pure=False,
            ): job
            for job in jobs
        }
        for future in as_completed(futures):
            yield futures[future], future.result()


def _gathered(jobs: list[Job], done: dict[str, JobResult], outcome: Outcome) -> Outcome:
    """The outcome with the rows, warnings and floors of every finished job, in job order and
    with each job's own labels."""
    outcome.rows, outcome.floors, outcome.gaps, outcome.warnings = [], [], [], {}
    for job in jobs:
        result = done.get(job.key)
        if result is None:
            continue
        outcome.rows.extend(job.labelled(result.rows))
        outcome.floors.extend(job.labelled(result.floors))
        outcome.gaps.extend(job.labelled(result.gaps))
        for message in result.warnings:
            outcome.warnings.setdefault(message, []).append(job.label)
    return outcome


def run_jobs(
    jobs: list[Job],
    out: Path | None = None,
    use_cache: bool = True,
    serial: bool = False,
    workers: int = 2,
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> Outcome:
    """Run the jobs not already in out/jobs (serially or on Dask) and return all their rows in
    job order; on SIGINT or SIGTERM raise Interrupted with the rows of the jobs done so far.

    Serially the first signal is only recorded and the study stops after the job in progress,
    so no rendering is cut off inside a backend (a KeyboardInterrupt in the middle of a GL or
    warp call could crash the process at exit); a second one stops at once."""
    cache = JobCache(out)
    done: dict[str, JobResult] = {}
    for job in jobs:
        result = cache.get(job)
        if result is not None:
            done[job.key] = result
    pending = list({job.key: job for job in jobs if job.key not in done}.values())
    outcome = Outcome(cached=len({job.key for job in jobs}) - len(pending))
    meter = Progress(len(pending), outcome.cached, progress)
    with StopRequests() as stop:
        stop.deferred = serial
        try:
            if pending:
                finished = (
                    _serial(pending, use_cache)
                    if serial
                    else _distributed(pending, use_cache, workers, scheduler)
                )
                with contextlib.closing(finished):  # a stop ends the cluster here, not at exit
                    for job, result in finished:
                        cache.put(job, result)
                        done[job.key] = result
                        outcome.ran += 1
                        meter.tick(job)
                        if stop.signum is not None:
                            rows = _gathered(jobs, done, outcome).rows
                            raise Interrupted(rows, signum=stop.signum)
        except (KeyboardInterrupt, StoppedAtOnce) as cut:
            signum = getattr(cut, "signum", signal.SIGINT)
            raise Interrupted(_gathered(jobs, done, outcome).rows, signum=signum) from None
    return _gathered(jobs, done, outcome)
