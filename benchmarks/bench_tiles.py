"""The cost of tiles: a multi-frame untiled against the same in tiles, per backend, as a ratio.

    python -m benchmarks.bench_tiles [--backends moderngl,warp] [--size 1280x720]
                                     [--tile 256x256] [--frames 4]

In one run, on this machine: the default pipeline's multi-frame untiled (a backend open on the
image, the clock started after open), then in tiles (mfpipe.tiles.render_tile of every tile
with its guard band, one backend open on the tiles' targets), both best of --repeat; it
prints the two wall and CPU times (CPU: every thread of the process), their ratios and whether
the tiled image is the untiled one bit for bit, with the load average before and after. Not a
test (no timing is asserted).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from mfpipe import tiles
from mfpipe.contract import Plan, PreparedScene
from mfpipe.default import default_pipeline
from mfpipe.plugins import create
from mfpipe.scheduler import Renderer


def _since(start: tuple[float, float]) -> tuple[float, float]:
    """Wall and CPU seconds (every thread of this process: the renderer's too) since start."""
    return time.perf_counter() - start[0], time.process_time() - start[1]


def _untiled(
    backend: str, plan: Plan, scene: PreparedScene
) -> tuple[tuple[float, float], np.ndarray]:
    """Seconds of the untiled multi-frame (open not counted) and its image."""
    chosen = create(backend)
    chosen.open(scene, plan)
    try:
        start = time.perf_counter(), time.process_time()
        for i in range(plan.frames):
            chosen.render(plan.samples.frame(i), plan.dirty(i))
            chosen.accumulate(1.0 / (i + 1))
        chosen.sync()
        return _since(start), chosen.read("accumulated")
    finally:
        chosen.close()


def _tiled(
    backend: str, plan: Plan, scene: PreparedScene, tile: tuple[int, int]
) -> tuple[tuple[float, float], np.ndarray]:
    """Seconds of every tile's multi-frame (open not counted) and the assembled image."""
    band = tiles.guard_band(plan)
    grid = tiles.grid(plan.size, tile)
    buffer = tiles.buffer_size(plan.size, tile, band)
    chosen = create(backend)
    chosen.open(scene, tiles.tile_plan(plan, grid[0], band, buffer))
    image = np.zeros((plan.size[1], plan.size[0], 4), np.float32)
    try:
        start = time.perf_counter(), time.process_time()
        for t in grid:
            pixels = tiles.render_tile(chosen, plan, t, band)
            image[t.y : t.y + t.height, t.x : t.x + t.width] = pixels
        return _since(start), image
    finally:
        chosen.close()


def main() -> None:
    """Time each backend untiled and tiled, print the ratio."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--backends", default="moderngl,warp")
    parser.add_argument("--size", default="1280x720")
    parser.add_argument("--tile", default="256x256")
    parser.add_argument("--frames", type=int, default=4)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    tile = tuple(int(v) for v in args.tile.split("x"))
    print(f"load before {os.getloadavg()[0]:.2f}")
    for backend in args.backends.split(","):
        with Renderer(default_pipeline(), backend, frames=args.frames, size=size) as r:
            plan, scene = r.plan, r.scene
        whole = min((_untiled(backend, plan, scene) for _ in range(args.repeat)),
                    key=lambda run: run[0])  # fmt: skip
        parts = min((_tiled(backend, plan, scene, tile) for _ in range(args.repeat)),  # type: ignore[arg-type]
                    key=lambda run: run[0])  # fmt: skip
        same = np.array_equal(whole[1], parts[1])
        (wall, cpu), (tiled_wall, tiled_cpu) = whole[0], parts[0]
        print(f"{backend} {args.size} tiles {args.tile}, {args.frames} frames: untiled "
              f"{wall:.2f} s ({cpu:.2f} s CPU), tiled {tiled_wall:.2f} s ({tiled_cpu:.2f} s "
              f"CPU), ratio {tiled_wall / wall:.2f} wall, {tiled_cpu / cpu:.2f} CPU, "
              f"bit-identical {same}")  # fmt: skip
    print(f"load after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
