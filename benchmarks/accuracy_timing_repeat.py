"""Does the default `mfpipe accuracy` time its configurations alike twice, and how long is it?

Usage: ``python -m benchmarks.accuracy_timing_repeat`` runs the default study twice: the first
run from nothing (a fresh reference cache and OUT folder: its wall time is what a user waits
for), the second with the first one's finished jobs and references (errors are deterministic,
so only its timing phase runs again). It prints (a) each run's wall time and phases, (b) the
agreement of the two rankings by frame time relative to the calibration (Spearman, whether the
order is identical, and the pairs that swap although their spreads over the repeats do not
overlap: the ranking rule, since configurations whose spreads overlap are within noise), (c)
how many configurations' frame_relative agree within 10 %, (d) the load average before and
after, with the seconds of a small fixed render timed before each run (the calibration that
turns a loaded machine's walls into a quiet one's: ratio of the two machines' seconds), and
whether any `off` row is slower per frame than its effect on. ``... acc1/ acc2/`` compares two
folders of earlier runs instead.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from scipy.stats import spearmanr

from mfpipe.accuracy.report import report_from_json
from mfpipe.accuracy.variants import OFF

APART = 1.10
"""Two relative frame times within this ratio of each other agree."""


def timings(folder: Path) -> tuple[dict[tuple, dict], dict]:
    """Per (backend, stack, settings): the timing columns of a study folder; its meta."""
    report = report_from_json(json.loads((Path(folder) / "report.json").read_text()))
    out: dict[tuple, dict] = {}
    for r in report.rows:
        if r.get("frame_relative") is not None:
            out.setdefault((r["backend"], r["stack"], r["settings"]), r)
    return out, report.meta


def separated(row: dict, other: dict) -> bool:
    """Whether two configurations' spreads of frame_relative over the repeats do not overlap."""
    low, high = row["frame_relative_min"], row["frame_relative_max"]
    return high < other["frame_relative_min"] or other["frame_relative_max"] < low


def swapped(a: dict[tuple, dict], b: dict[tuple, dict], keys: list[tuple]) -> list[tuple]:
    """Pairs separated (spreads apart) in either run whose order by frame_relative differs."""
    out = []
    for i, x in enumerate(keys):
        for y in keys[i + 1 :]:
            apart = separated(a[x], a[y]) or separated(b[x], b[y])
            first = a[x]["frame_relative"] > a[y]["frame_relative"]
            if apart and first != (b[x]["frame_relative"] > b[y]["frame_relative"]):
                out.append((x, y))
    return out


def off_slower(rows: dict[tuple, dict], folder: Path) -> list[str]:
    """`off` settings slower per frame (relative to the calibration) than the stack as
    written on the same sweep, their spreads apart (overlapping ones are within noise)."""
    report = report_from_json(json.loads((Path(folder) / "report.json").read_text()))
    written = report.meta["as_written"]
    cost = {(r["backend"], r["stack"], r["sweep"], r["setting"]): r for r in report.frame_cost()}
    out = []
    for (backend, stack, sweep, setting), off in cost.items():
        on = rows.get((backend, stack, written[stack]))
        slower = on is not None and off["frame_relative"] > on["frame_relative"]
        if setting == OFF and slower and separated(off, on):  # overlapping: within noise
            out.append(f"{backend} {stack} {sweep}: off {off['frame_relative']:.3f}")
    return out


def load_line(meta: dict) -> str:
    """Load averages, cores and phase walls of a run."""
    parts = []
    for backend, t in meta.get("timing", {}).get("backends", {}).items():
        m = t["machine"]
        parts.append(
            f"{backend} timing phase: load {m['load_before']:.2f} -> {m['load_after']:.2f} on "
            f"{m['cores']} cores{' (LOADED)' if m['loaded'] else ''}, {m['seconds']:.0f} s"
        )
    walls = meta.get("walls", {})
    if walls:
        parts.append(f"jobs {walls['jobs']:.0f} s, timing {walls['timing']:.0f} s")
    return "; ".join(parts)


def small_render(rounds: int = 3) -> float:
    """Median wall seconds of a fixed small render (all default effects, 128x72, n = 16)."""
    import warnings

    from mfpipe.cli import values
    from mfpipe.scheduler import Renderer

    pipeline = values.pipeline(None)
    seconds = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(rounds + 1):  # the first opens the process's context: left out
            started = time.perf_counter()
            with Renderer(pipeline, size=(128, 72), frames=16) as renderer:
                renderer.run()
                renderer.image()
            seconds.append(time.perf_counter() - started)
    return statistics.median(seconds[1:])


def study(out: Path, cache: Path) -> float:
    """Run the default study into out with the reference cache at cache; its wall seconds."""
    env = {**os.environ, "MFPIPE_CACHE": str(cache)}
    command = [sys.executable, "-m", "mfpipe", "accuracy", "--out", str(out), "-q"]
    started = time.perf_counter()
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started


def twice(folder: Path) -> tuple[Path, Path]:
    """The default study run twice under folder (the second reusing the first's jobs)."""
    first, second, cache = folder / "run1", folder / "run2", folder / "cache"
    for index, out in enumerate((first, second)):
        if index:
            shutil.copytree(first / "jobs", second / "jobs")
        render = small_render()
        load = os.getloadavg()[0]
        wall = study(out, cache)
        print(
            f"(a) run {index + 1}: {wall:.1f} s wall{' (timing phase only)' if index else ''}; "
            f"small render {render:.3f} s before it; load {load:.2f} -> {os.getloadavg()[0]:.2f}",
            flush=True,
        )
    return first, second


def compare(first: Path, second: Path) -> None:
    """Print the comparison of two study folders."""
    (a, meta_a), (b, meta_b) = timings(first), timings(second)
    keys = sorted(set(a) & set(b))
    ratios = [b[k]["frame_relative"] / a[k]["frame_relative"] for k in keys]
    within = sum(1 / APART <= r <= APART for r in ratios)
    rho = spearmanr([a[k]["frame_relative"] for k in keys], [b[k]["frame_relative"] for k in keys])
    same = sorted(keys, key=lambda k: a[k]["frame_relative"]) == sorted(
        keys, key=lambda k: b[k]["frame_relative"]
    )
    swaps = swapped(a, b, keys)
    print(f"{len(keys)} configurations timed in both runs")
    print(f"(d) run 1 {load_line(meta_a)}")
    print(f"(d) run 2 {load_line(meta_b)}")
    print(
        f"(b) ranking by frame_relative: Spearman {rho.statistic:.4f}, identical order: "
        f"{'yes' if same else 'no'}; swaps of pairs whose spreads do not overlap: {len(swaps)}"
    )
    for x, y in swaps[:5]:
        print(f"      {x[1]} {x[2]}  <->  {y[1]} {y[2]}")
    print(
        f"(c) frame_relative run 2 / run 1: {within}/{len(keys)} within 10 %, "
        f"range {min(ratios):.3f}-{max(ratios):.3f}"
    )
    for folder, rows in ((first, a), (second, b)):
        slow = off_slower(rows, folder)
        print(f"{folder}: off slower per frame than on: {len(slow)} {'; '.join(slow)}")


def main(argv: list[str] | None = None) -> int:
    """Run the default study twice (or take two folders) and print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", type=Path, nargs="*", help="two study folders to compare")
    parser.add_argument("--keep", type=Path, help="run the studies here (default: a temp dir)")
    args = parser.parse_args(argv)
    if len(args.folders) == 2:
        compare(*args.folders)
        return 0
    if args.folders:
        parser.error("give two folders, or none to run the study twice")
    if args.keep:
        args.keep.mkdir(parents=True, exist_ok=True)
        compare(*twice(args.keep))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        compare(*twice(Path(tmp)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
