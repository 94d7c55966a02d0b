"""`mfpipe accuracy`: error against references per frame count, and what each setting costs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from mfpipe import cluster
from mfpipe import plugins as registry
from mfpipe.cli import values
from mfpipe.cli.parser import AddCommand

if TYPE_CHECKING:
    from mfpipe.accuracy import Size


def cmd_accuracy(args: argparse.Namespace) -> int:
    """Error against references per frame count and, timed apart, what each setting costs; with
    --budget, the combined setting with the lowest predicted error within that time, rendered
    and checked.

    SIGINT or SIGTERM writes rows.csv and report.json with the jobs finished so far and exits
    with 130 or 143; run again with the same --out to resume (finished jobs are read from
    OUT/jobs/).
    """
    from mfpipe import accuracy as study

    size = study.FULL if args.full else study.DEFAULT
    pipeline = values.pipeline(args.pipeline)
    try:
        sweeps, modes = study.study_sweeps(args.sweeps), study.study_modes(args.modes)
        if args.scheduler:
            cluster.checked(args.scheduler)
    except (study.StudyError, cluster.SchedulerError) as exc:
        print(f"mfpipe accuracy: {exc}", file=sys.stderr)
        return 2
    backends = args.backends or pipeline.backends
    if not args.backends and not size.every_backend:
        ready = [state.name for state in registry.status(backends) if state.available]
        backends = ready[:1] or backends[:1]
    say = None if args.quiet else lambda text: print(text, file=sys.stderr, flush=True)
    out = Path(args.out) if args.out else None
    try:
        report = study.accuracy(
            pipeline,
            backends=backends,
            frames=tuple(args.frames or size.frames),
            sweeps=sweeps,
            modes=modes,
            reference_frames=args.reference_frames or size.reference_frames,
            use_cache=not args.no_cache,
            out=out,
            serial=args.serial,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=say,
            size=args.size or size.size,
            extra_frames=None if args.frames else size.extra_frames,
            repeats=args.repeats,
            **_planned(size),
        )
    except study.Interrupted as stop:
        if out is not None and stop.report is not None:
            study.write_report(stop.report, out, plots=False)
        where = f"; wrote {out}/rows.csv, run again to resume" if out is not None else ""
        print(f"mfpipe accuracy: interrupted, {len(stop.rows)} rows{where}", file=sys.stderr)
        return stop.exit_code
    if out is not None:  # before the budget's check render: the study's files are kept
        written = study.write_report(report, out)
        print(f"wrote {len(written)} files to {out}", file=sys.stderr)
    if args.budget is None:
        print(report.table())
    else:
        answers = study.budget_answers(report, args.budget, pipeline, use_cache=not args.no_cache)
        print("\n".join(line for answer in answers for line in answer.lines()))
    return 0


def _planned(size: Size) -> dict:
    """What a study's Size (DEFAULT or FULL) sets besides its frames and output size."""
    return {"extra_stacks": size.extra_stacks, "costlier": size.costlier, "prefixed": size.prefixed}


def register(add: AddCommand) -> None:
    """The accuracy subcommand."""
    p = add("accuracy", cmd_accuracy, "error against references per frame count and time")
    p.add_argument("pipeline", nargs="?", metavar="PIPELINE")
    p.add_argument(
        "--backends", type=values.names, help="comma-separated, default: the first available"
    )
    p.add_argument(
        "--frames",
        type=values.frame_list,
        help="frame counts n, default 1,2,4,...,128 (format: 512)",
    )
    p.add_argument(
        "--size", type=values.size, help="output size WxH, default 128x72 (--full: 320x180)"
    )
    p.add_argument("--sweeps", help="kernel,format,ssao_samples,shadow_map (default: all)")
    p.add_argument("--modes", help="own,prefix: own-n multi-frames and/or stopping early")
    p.add_argument(
        "--full", action="store_true", help="n = 1..256 at 320x180 on every backend, every option"
    )
    p.add_argument(
        "--budget", type=values.seconds, help="the best combined setting within, e.g. 2s, checked"
    )
    p.add_argument(
        "--reference-frames",
        type=values.frames,
        help="frames of the references (16 x the largest n)",
    )
    p.add_argument(
        "--repeats", type=values.frames, default=3, help="timing rounds per configuration (3)"
    )
    p.add_argument("--no-cache", action="store_true", help="recompute references")
    p.add_argument("--out", help="folder for rows.csv, report.json, plots and jobs/ (resume)")
    p.add_argument("--serial", action="store_true", help="run the jobs in this process")
    p.add_argument("--workers", type=values.frames, default=2, help="local Dask worker processes")
    p.add_argument("--scheduler", metavar="local[:N]|ADDRESS", help=values.SCHEDULER_HELP)
    p.add_argument("-q", "--quiet", action="store_true", help="no progress lines")
