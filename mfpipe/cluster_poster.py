"""A poster's tiles (mfpipe.poster) as Dask tasks: each tile, all its frames, one task.

The plan and the prepared scene are scattered to every worker once; each worker thread opens
its backend once on the tiles' targets and keeps it for all its tiles (a GL context is its
thread's), and a task returns its tile's pixels in the file's pixel type. The client writes
them through mfpipe.poster.Strips: a strip goes into the file once all its tiles are back, so
tiles finishing out of order wait there. Tiles are submitted in the file's order, at most a
strip of tiles plus one per worker thread ahead of the last strip written, so the client holds
at most that many tiles (those waiting and those in flight), never the image. Tiles are
independent (a tile's first frame runs every pass), so the file is the serial poster's, bit
for bit, whatever worker renders which tile. A worker lost mid-run costs only its tiles in
flight: Dask runs them again elsewhere. A stop signal (deferred) ends the run when the next
tile is back: the tiles finished are written, the others left transparent and named.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mfpipe import cluster, tiles
from mfpipe.blocks import BlockError
from mfpipe.contract import Plan, PreparedScene
from mfpipe.plugins import Backend, create
from mfpipe.poster import (
    Job,
    OnTile,
    Poster,
    Strips,
    TileProgress,
    file_pixels,
    open_tiles,
    poster_file,
)
from mfpipe.stop_signals import StopRequests


@dataclass
class TileResult:
    """One tile's task result: its pixels as the file stores them and how long it took."""

    index: int
    pixels: np.ndarray
    seconds: float
    backend: str


_OPEN: dict[int, tuple[str, Backend]] = {}
"""Per worker thread, the backend open on the tiles of the last poster it rendered (key), so a
worker opens it once, not once per tile; closed when the thread renders another poster."""


def _backend(
    key: str, plan: Plan, scene: PreparedScene, spec: str | list[str], tile: tuple[int, int]
) -> Backend:
    """This thread's backend open for key's tiles, opened (the previous one closed) when new."""
    thread = threading.get_ident()
    held = _OPEN.get(thread)
    if held is not None and held[0] == key:
        return held[1]
    if held is not None:
        del _OPEN[thread]
        held[1].close()
    backend = create(spec)
    open_tiles(backend, scene, plan, tile)
    _OPEN[thread] = (key, backend)
    return backend


def render_tile_task(
    key: str,
    plan: Plan,
    scene: PreparedScene,
    spec: str | list[str],
    tile: tuple[int, int],
    index: int,
    suffix: str,
) -> TileResult:
    """Tile index of plan's poster in tiles of size tile, all frames, as the file stores it
    (a Dask task; key names the poster and backend, so a worker reuses its open backend)."""
    backend = _backend(key, plan, scene, spec, tile)
    began = time.perf_counter()
    t = tiles.grid(plan.size, tile)[index]
    pixels = tiles.render_tile(backend, plan, t, tiles.guard_band(plan))
    return TileResult(index, file_pixels(pixels, suffix), time.perf_counter() - began, backend.name)


def render_poster_on_cluster(
    job: Job,
    scheduler: str | cluster.Scheduler,
    spec: str | list[str],
    output: Path,
    meta: dict[str, object],
    stop: StopRequests,
    progress: OnTile | None = None,
) -> Poster:
    """Render job's tiles as tasks on the named scheduler (workers starting spec, which must
    give job.backend's backend) and write output strip by strip as they come back."""
    from dask.base import tokenize

    plan, grid = job.plan, tiles.grid(job.plan.size, job.tile)
    started = time.perf_counter()
    stop.deferred = True
    with cluster.client(scheduler) as client, poster_file(output, plan, job.tile, meta) as strips:
        shared = client.scatter([plan, job.scene], broadcast=True)
        key = tokenize(shared[0].key, shared[1].key, spec, job.tile)

        def submit(index: int) -> Any:
            return client.submit(
                render_tile_task, key, *shared, spec, job.tile, index, output.suffix.lower(),
                key=f"mfpipe-tile-{key}-{index}", pure=False,
            )  # fmt: skip

        ahead = len(strips.strips[grid[0].y]) + sum(client.nthreads().values())
        _collect(submit, grid, strips, ahead, job.backend.name, stop, progress, started, plan)
    return Poster(strips.done, strips.missing(), time.perf_counter() - started)


def _collect(
    submit: Any,
    grid: list[tiles.Tile],
    strips: Strips,
    ahead: int,
    backend: str,
    stop: StopRequests,
    progress: OnTile | None,
    started: float,
    plan: Plan,
) -> None:
    """Submit tiles in order, at most `ahead` past the strips written, and add each to strips
    as it comes back; on a stop signal cancel the rest."""
    from dask.distributed import as_completed

    pending = as_completed()
    futures: list[Any] = []
    while len(futures) < min(ahead, len(grid)):
        futures.append(submit(len(futures)))
        pending.add(futures[-1])
    for future in pending:
        result: TileResult = future.result()
        if result.backend != backend:
            raise BlockError(
                f"tiles rendered on {backend} and on {result.backend} (the workers differ in "
                "what they can start): name one backend"
            )
        strips.add(grid[result.index], result.pixels)
        if progress is not None:
            at = time.perf_counter() - started
            progress(TileProgress(len(strips.done), len(grid), plan.frames, plan.frames, at))
        if stop.signum is not None:
            for left in futures:
                left.cancel()
            return
        while len(futures) < len(grid) and len(futures) - strips.written < ahead:
            futures.append(submit(len(futures)))
            pending.add(futures[-1])
