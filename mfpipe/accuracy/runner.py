"""Running a study's jobs: in-process or on Dask distributed, resumable, with an ETA.

Jobs are independent, so they run on a Dask cluster: a LocalCluster of processes with one
thread each by default (moderngl's EGL context belongs to its process, so every task creates
its Renderers itself), or the scheduler at an address for a real cluster. Each reference image
is one task that the jobs needing it wait for. A finished job's rows go to OUT/jobs/<hash>.json
at once, so a study that is interrupted resumes where it stopped; rows come back in job order,
whatever order the jobs finished in, so every run of a study gives the same rows.
"""

from __future__ import annotations

import contextlib
import json
import logging
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mfpipe.accuracy.jobs import Job, Reference, make_reference, run_job
from mfpipe.imageio import atomic_path
from mfpipe.stop_signals import Interrupted as StoppedAtOnce
from mfpipe.stop_signals import StopRequests


class Interrupted(Exception):
    """The study was stopped (SIGINT or SIGTERM, signum); rows holds the rows of the jobs
    finished so far (and report, where the caller made one of them)."""

    def __init__(
        self, rows: list[dict], report: object = None, signum: int = signal.SIGINT
    ) -> None:
        super().__init__(f"interrupted with {len(rows)} rows")
        self.rows, self.report, self.signum = rows, report, signum

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process the signal ended."""
        return 128 + self.signum


@dataclass
class Outcome:
    """The rows of a study in job order, and how many jobs ran now and came from the cache."""

    rows: list[dict] = field(default_factory=list)
    ran: int = 0
    cached: int = 0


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

    def get(self, job: Job) -> list[dict] | None:
        """The job's cached rows, or None."""
        if self.folder is None:
            return None
        path = self.folder / f"{job.key}.json"
        return json.loads(path.read_text())["rows"] if path.exists() else None

    def put(self, job: Job, rows: list[dict]) -> None:
        """Keep the job's rows (atomically: an interrupted write leaves no file)."""
        if self.folder is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.folder / f"{job.key}.json") as tmp:
            tmp.write_text(json.dumps({"job": job.label, "rows": rows}))


def _serial(jobs: list[Job], use_cache: bool) -> Iterator[tuple[Job, list[dict]]]:
    """Run the jobs one after the other in this process, each reference made once."""
    images: dict[str, object] = {}

    def image(ref: Reference):
        if ref.key not in images:
            images[ref.key] = make_reference(ref, use_cache)
        return images[ref.key]

    for job in jobs:
        yield job, run_job(job, [image(r) for r in job.references], [image(r) for r in job.region])


def _distributed(
    jobs: list[Job], use_cache: bool, workers: int, scheduler: str | None
) -> Iterator[tuple[Job, list[dict]]]:
    """Run the jobs on Dask (a LocalCluster of `workers` one-thread processes, or the scheduler
    at an address); yield each job with its rows as it finishes."""
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # a free port: never "8787 is already in use"
            silence_logs=logging.ERROR,
        )
    client = Client(scheduler or cluster)
    try:
        refs = {}
        for job in jobs:
            for ref in (*job.references, *job.region):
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
                key=f"job-{job.key}",
                pure=False,
            ): job
            for job in jobs
        }
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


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
    done: dict[str, list[dict]] = {}
    for job in jobs:
        rows = cache.get(job)
        if rows is not None:
            done[job.key] = rows
    pending = list({job.key: job for job in jobs if job.key not in done}.values())
    outcome = Outcome(cached=len(jobs) - len(pending))
    meter = Progress(len(pending), outcome.cached, progress)

    def in_order() -> list[dict]:
        return [row for job in jobs if job.key in done for row in done[job.key]]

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
                    for job, rows in finished:
                        cache.put(job, rows)
                        done[job.key] = rows
                        outcome.ran += 1
                        meter.tick(job)
                        if stop.signum is not None:
                            raise Interrupted(in_order(), signum=stop.signum)
        except (KeyboardInterrupt, StoppedAtOnce) as cut:
            signum = getattr(cut, "signum", signal.SIGINT)
            raise Interrupted(in_order(), signum=signum) from None
    outcome.rows = in_order()
    return outcome
