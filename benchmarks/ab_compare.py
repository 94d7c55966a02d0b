"""Before/after timings of two source trees, interleaved, with the images compared byte for byte.

Usage: ``python -m benchmarks.ab_compare --base OLD_TREE --new NEW_TREE --backend warp``
(a tree is a checkout of mfpipe, e.g. ``git archive HEAD~1 | tar -x -C /tmp/old``). One worker
process per tree opens the same benchmark case (benchmarks.scenarios) with that tree's code;
the workers then render one MF32 each in turn, base, new, base, new, ..., so that a change of
load on a shared machine hits both alike. It prints each round's ms per frame, the medians and
the median of the per-round ratios new / base, in wall time and in the process's CPU time (the
work done, which other load on the machine disturbs far less than the wall time), and whether
the two multi-frames have the same bytes (a speed-up must not move a pixel). ``--profile``
adds each pass's CPU ms per frame (mfpipe's per-pass profile, timed with the CPU clock).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

FRAMES = 32
"""Frames of the multi-frame each turn renders (the README's MF32)."""


def worker(backend: str, scene: str, effects: str, size: str, profiled: bool) -> None:
    """Open the case with the code on sys.path, then render an MF32 per line read from stdin,
    answering its wall and CPU ms per frame (the process's, all threads: llvmpipe's and warp's
    launch threads too), with profiled each pass's CPU ms per frame, and the sha256 of the
    multi-frame as one JSON line."""
    import warnings

    import mfpipe
    from benchmarks.scenarios import pipeline

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 'nothing varies' for the no-effects stack
        r = mfpipe.Renderer(pipeline(scene, effects, size, FRAMES), backend=backend,
                            profile=profiled)
    wall = time.perf_counter
    with r:
        r.step(2)  # warm-up: first-use costs are set-up, not frame time
        print(json.dumps({"ready": True}), flush=True)
        for _ in sys.stdin:
            times: list[float] = []
            r.backend.clear_profile()
            cpu = time.process_time()
            if profiled:  # the renderer times passes with perf_counter: make it read CPU time
                time.perf_counter = time.process_time
            try:
                for _ in range(FRAMES // r.frames):  # n = 1 (no effects): its frame, 32 times
                    started = wall()
                    r.restart()
                    r.run()
                    times.append((wall() - started) / r.frames)
            finally:
                time.perf_counter = wall
            frames = len(times) * r.frames
            passes = {k: 1000 * sum(v) / frames for k, v in r.backend.pass_times.items()}
            answer = {"ms": 1000 * sum(times) / len(times),
                      "cpu_ms": 1000 * (time.process_time() - cpu) / frames, "passes": passes,
                      "sha256": hashlib.sha256(r.image().tobytes()).hexdigest()}
            print(json.dumps(answer), flush=True)


def start(tree: Path, args: argparse.Namespace) -> subprocess.Popen:
    """A worker running tree's mfpipe (PYTHONPATH=tree), once it has opened its renderer."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    command = [sys.executable, __file__, "--worker", "--backend", args.backend, "--scene",
               args.scene, "--effects", args.effects, "--size", args.size,
               *(["--profile"] if args.profile else [])]
    process = subprocess.Popen(command, env=env, cwd=tree, stdin=subprocess.PIPE,
                               stdout=subprocess.PIPE, text=True)
    if not json.loads(process.stdout.readline() or "{}").get("ready"):  # type: ignore[union-attr]
        raise RuntimeError(f"the worker of {tree} did not start (see its errors above)")
    return process


def turn(process: subprocess.Popen) -> dict:
    """One MF32 of a worker: its ms per frame and image digest."""
    process.stdin.write("go\n")  # type: ignore[union-attr]
    process.stdin.flush()  # type: ignore[union-attr]
    return json.loads(process.stdout.readline())  # type: ignore[union-attr]


def compare(args: argparse.Namespace) -> str:
    """The rounds, medians, ratio and image check as text."""
    trees = {"base": Path(args.base).resolve(), "new": Path(args.new).resolve()}
    before = os.getloadavg()
    workers = {name: start(tree, args) for name, tree in trees.items()}
    results: dict[str, list[dict]] = {name: [] for name in trees}
    try:
        for _ in range(args.rounds):
            for name, process in workers.items():
                results[name].append(turn(process))
    finally:
        for process in workers.values():
            process.stdin.close()  # type: ignore[union-attr]
            process.wait()
    after = os.getloadavg()
    lines = [
        f"{args.backend}, {args.scene}, {args.size}, {args.effects}: MF{FRAMES}, "
        f"{args.rounds} interleaved rounds; load average {before[0]:.1f} before, "
        f"{after[0]:.1f} after",
    ]
    for key, what in (("ms", "wall"), ("cpu_ms", "CPU")):
        base = [r[key] for r in results["base"]]
        new = [r[key] for r in results["new"]]
        ratios = [n / b for b, n in zip(base, new, strict=True)]
        lines += [
            f"{what} ms/frame, base: " + ", ".join(f"{v:.1f}" for v in base),
            f"{what} ms/frame, new:  " + ", ".join(f"{v:.1f}" for v in new),
            f"{what}: median base {statistics.median(base):.1f}, new "
            f"{statistics.median(new):.1f}; new/base per round: median "
            f"{statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f}); "
            f"fastest rounds {min(new) / min(base):.3f}",
        ]
    for name in results["base"][0]["passes"]:
        base = [r["passes"][name] for r in results["base"]]
        new = [r["passes"][name] for r in results["new"]]
        ratios = [n / b for b, n in zip(base, new, strict=True)]
        lines.append(
            f"pass {name}, CPU ms/frame: median base {statistics.median(base):.2f}, new "
            f"{statistics.median(new):.2f}; new/base per round: median "
            f"{statistics.median(ratios):.3f} (min {min(ratios):.3f}, max {max(ratios):.3f})")
    same = {r["sha256"] for r in results["base"] + results["new"]}
    lines.append(
        "images: " + ("byte-identical" if len(same) == 1 else f"DIFFER ({len(same)} digests)"))
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    """Compare the trees (or, with --worker, serve as one tree's worker)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--base", help="the tree before the change")
    parser.add_argument("--new", default=".", help="the tree after it (default: here)")
    parser.add_argument("--backend", default="warp")
    parser.add_argument("--scene", default="large")
    parser.add_argument("--effects", default="all")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--profile", action="store_true",
                        help="also each pass's CPU ms per frame (every pass synchronised)")
    args = parser.parse_args(argv)
    if args.worker:
        worker(args.backend, args.scene, args.effects, args.size, args.profile)
        return 0
    if not args.base:
        parser.error("--base TREE is required")
    text = compare(args)
    print(text)
    return 0 if "byte-identical" in text else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
