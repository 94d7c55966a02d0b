"""One process against a LocalCluster of 2 workers (issue 28, item 4), and what a task costs.

    python -m benchmarks.bench_cluster [--backend warp] [--size 960x540] [--frames 32]
                                       [--bandwidth 1e9]

In one run, on this machine: the serial multi-frame (a Renderer in this process, open before
the clock starts) against the same multi-frame in blocks on a LocalCluster of 2 one-thread
workers (mfpipe.cluster_render; the cluster started and warmed by one run first, so each
worker has its Renderer open), as a ratio; the per-task overhead (the wall time of a 1-frame
block, sent and fetched one at a time, minus the frame's own time on the worker); the bytes
per task (pickled arguments, result, and the scene scattered once per worker). From those it
predicts the speed-up on k machines of a 1024-frame 3840x2160 render and of an A0 poster
(9933x14043 at 300 dpi, 16 frames, 1024x1024 tiles as tasks), the frame time scaled by pixels
and the results sent to the client at --bandwidth bits/s (an assumption, not measured). The
load average before and after is printed with it. Not a test (no timing is asserted).
"""

from __future__ import annotations

import argparse
import math
import os
import pickle
import statistics
import time
import warnings

import mfpipe
from mfpipe import blocks, cluster
from mfpipe.cluster_render import render_on_cluster
from mfpipe.default import default_pipeline
from mfpipe.scheduler import with_overrides
from mfpipe_schemas import Pipeline

OVERHEAD_TASKS = 8
"""1-frame blocks timed one at a time for the per-task overhead (the median is reported)."""
POSTER = (9933, 14043)
"""An A0 poster at 300 dpi, in pixels."""
POSTER_FRAMES, TILE = 16, 1024
"""The poster's frames and the side of its square tiles (each tile one task, all frames)."""
VIDEO = (3840, 2160, 1024)
"""The 4K render: width, height, frames."""


def serial_seconds(pipeline: Pipeline, backend: str) -> tuple[float, float]:
    """Wall seconds of the whole multi-frame in this process (open before), and per frame."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with mfpipe.Renderer(pipeline, backend, check_agreement=False) as renderer:
            began = time.perf_counter()
            renderer.run()
            wall = time.perf_counter() - began
            return wall, statistics.median(renderer.frame_times)


def cluster_seconds(pipeline: Pipeline, backend: str, address: str) -> float:
    """Wall seconds of the multi-frame in blocks on the cluster at address (workers warm)."""
    began = time.perf_counter()
    run = render_on_cluster(pipeline, address, backend)
    assert run.complete
    return time.perf_counter() - began


def task_costs(pipeline: Pipeline, backend: str, address: str) -> dict[str, float]:
    """Per-task overhead (median wall of a 1-frame block minus its frame's time) and bytes."""
    from dask.distributed import Client

    from mfpipe.plan import make_plan
    from mfpipe.prepare import prepare_scene

    scene = prepare_scene(pipeline.scene)
    frames = make_plan(pipeline, scene).frames
    key = f"bench-{time.time_ns()}"
    overheads, result_bytes = [], 0
    with Client(address) as client:
        shared = client.scatter([pipeline, scene], broadcast=True)
        client.submit(blocks.render_block, key, *shared, backend, 0, 1, pure=False).result()
        for i in range(OVERHEAD_TASKS):
            start = i % frames
            began = time.perf_counter()
            future = client.submit(
                blocks.render_block, key, *shared, backend, start, start + 1, pure=False
            )
            partial = future.result()
            overheads.append(time.perf_counter() - began - partial.seconds[0])
            result_bytes = len(pickle.dumps(partial, protocol=5))
        arguments = len(pickle.dumps((key, *(f.key for f in shared), backend, 0, 1)))
    return {
        "overhead": statistics.median(overheads),
        "argument_bytes": arguments,
        "result_bytes": result_bytes,
        "scene_bytes": len(pickle.dumps((pipeline, scene), protocol=5)),
    }


def predicted(work: float, tasks: int, overhead: float, sent: float, k: int) -> float:
    """Seconds on k machines: the tasks in rounds of k (each its share of the work plus the
    overhead), or the results' transfer into the client, whichever is longer."""
    rounds = math.ceil(tasks / k)
    return max(rounds * (work / tasks + overhead), sent)


def predictions(frame_seconds: float, pixels: int, costs: dict[str, float], bits: float) -> str:
    """The two predictions as text, with their inputs."""
    per_pixel = frame_seconds / pixels
    width, height, frames = VIDEO
    video_work = frames * width * height * per_pixel
    video_tasks = min(frames, blocks.MAX_BLOCKS)
    video_sent = video_tasks * width * height * 4 * 8 * 8 / bits  # float64 sums
    tiles = math.ceil(POSTER[0] / TILE) * math.ceil(POSTER[1] / TILE)
    poster_work = POSTER_FRAMES * POSTER[0] * POSTER[1] * per_pixel
    poster_sent = POSTER[0] * POSTER[1] * 4 * 4 * 8 / bits  # finished tiles, float32
    lines = [
        f"inputs: {1e9 * per_pixel:.2f} ns per pixel and frame (measured), per-task overhead "
        f"{1000 * costs['overhead']:.1f} ms (measured), results to the client at {bits:.3g} "
        "bit/s (assumed)",
        f"4K ({width}x{height}, {frames} frames, {video_tasks} blocks, "
        f"{video_sent:.0f} s of transfer): serial {video_work:.0f} s",
        f"A0 ({POSTER[0]}x{POSTER[1]}, {POSTER_FRAMES} frames, {tiles} tiles, "
        f"{poster_sent:.0f} s of transfer): serial {poster_work:.0f} s",
        "k machines | 4K seconds (speed-up) | A0 seconds (speed-up)",
    ]
    for k in (1, 2, 4, 8, 16, 32, 64, 128):
        video = predicted(video_work, video_tasks, costs["overhead"], video_sent, k)
        poster = predicted(poster_work, tiles, costs["overhead"], poster_sent, k)
        lines.append(
            f"{k:>10} | {video:>8.0f} ({video_work / video:5.1f}x) | "
            f"{poster:>8.0f} ({poster_work / poster:5.1f}x)"
        )
    return "\n".join(lines)


def main() -> None:
    """Measure and print (see the module's docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--backend", default="warp")
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--frames", type=int, default=32)
    parser.add_argument("--bandwidth", type=float, default=1e9, help="bits/s to the client")
    args = parser.parse_args()
    pipeline = with_overrides(default_pipeline(), frames=args.frames, size=args.size)
    load = os.getloadavg()[0]
    serial, frame = serial_seconds(pipeline, args.backend)
    with cluster.client("local:2") as client:
        address = client.scheduler.address
        started = time.perf_counter()
        cluster_seconds(pipeline, args.backend, address)  # opens a Renderer on each worker
        first = time.perf_counter() - started
        local = cluster_seconds(pipeline, args.backend, address)
        costs = task_costs(pipeline, args.backend, address)
    width, height = (int(side) for side in args.size.split("x"))
    print(
        f"{args.backend} {args.size}, {args.frames} frames, load {load:.2f} -> "
        f"{os.getloadavg()[0]:.2f}, {os.cpu_count()} cores"
    )
    print(f"one process: {serial:.2f} s ({1000 * frame:.1f} ms per frame)")
    print(
        f"LocalCluster of 2: {local:.2f} s warm ({first:.2f} s the first run, opening); "
        f"one process / cluster = {serial / local:.2f}"
    )
    print(
        f"per task: overhead {1000 * costs['overhead']:.1f} ms, arguments "
        f"{costs['argument_bytes']} B, result {costs['result_bytes'] / 1e6:.1f} MB; the "
        f"scene and pipeline once per worker: {costs['scene_bytes'] / 1e6:.2f} MB"
    )
    print(predictions(frame, width * height, costs, args.bandwidth))


if __name__ == "__main__":
    main()
