"""Posters: an image rendered tile by tile (mfpipe.tiles) and streamed into its file.

Tiles run row by row from the top, each through all n frames (tiles outer, frames inner), so
memory holds one tile's targets and one row of tiles in the file's pixel type (each tile is
encoded as it finishes), never the image in float. Each finished row of tiles goes into the
file as scanlines (Strips, OpenImageIO, any format mfpipe writes; mfpipe.cluster_poster fills
the same Strips from tasks), into a temporary file renamed over the output at the end. A stop
signal ends the run after the tile in progress: the rows not rendered are written black and
transparent, the metadata names the tiles missing.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from mfpipe import tiles
from mfpipe.contract import Plan, PreparedScene
from mfpipe.errors import OutputError, PipelineError
from mfpipe.imageio import FORMATS, LOSSY, atomic_path, encode, image_spec
from mfpipe.plugins import Backend
from mfpipe.plugins.memory import host_memory
from mfpipe.stop_signals import StopRequests
from mfpipe_schemas import Pipeline
from mfpipe_schemas.pipeline import MAX_TARGET

TILE_BUDGET = 1 << 30
"""Bytes of one tile's targets that auto tiles aim at (the rest of the process stays small)."""
HOST_SHARE = 0.5
"""auto renders untiled while the untiled buffers need at most this share of the host's memory."""
TILE_STEP = 256
"""auto tile sides are multiples of this."""


@dataclass(frozen=True)
class TileProgress:
    """Where a tiled render is: tile (1-based) of tiles, frame of frames, seconds so far."""

    tile: int
    tiles: int
    frame: int
    frames: int
    seconds: float

    @property
    def eta(self) -> float:
        """Seconds left at the rate so far."""
        done = (self.tile - 1) * self.frames + self.frame
        return self.seconds * (self.tiles * self.frames - done) / max(done, 1)


OnTile = Callable[[TileProgress], None]
"""Called after each frame of each tile."""


def _need(backend: Backend, scene: PreparedScene, plan: Plan) -> int:
    """The backend's estimate of the bytes open() allocates for plan (0 when it has none)."""
    need = getattr(backend, "memory_need", None)
    return int(need(scene, plan)) if need is not None else 0


def layout(
    pipeline: Pipeline, scene: PreparedScene, plan: Plan, backend: Backend
) -> tuple[int, int] | None:
    """The tile size to render in, or None for untiled: output.tile as given; auto tiles
    when a side is over MAX_TARGET or the untiled buffers need over HOST_SHARE of the host's
    memory, in tiles whose targets (guard band included) need about TILE_BUDGET."""
    asked = pipeline.output.tile
    if asked == "none":
        return None
    if asked != "auto":
        return asked
    limit = host_memory()
    need = _need(backend, scene, plan)
    fits = limit is None or need <= HOST_SHARE * limit[0]
    if max(plan.size) <= MAX_TARGET and fits:
        return None
    width, height = plan.size
    fixed = _need(backend, scene, dataclasses.replace(plan, size=(1, 1)))
    per_pixel = max((need - fixed) / (width * height), 1.0)
    side = int(math.sqrt(TILE_BUDGET / per_pixel)) - 2 * tiles.guard_band(plan)
    side = max(TILE_STEP, side // TILE_STEP * TILE_STEP)
    return min(side, width), min(side, height)


STORED = {"uint8": np.uint8}
"""The pixel types held as such: a row of tiles takes 1 byte a channel (16-bit TIFF stays
float32, as OpenImageIO's own rounding to 16 bits differs from this one on a few values)."""


def file_pixels(image: np.ndarray, suffix: str) -> np.ndarray:
    """Linear float pixels as the file stores them (see imageio.encode), 8-bit ones quantised
    as OpenImageIO converts float (clamp(v * 255 + 0.5) truncated), so the bytes are those of
    write_image."""
    pixels = encode(image, suffix)
    pixels = pixels[..., :3] if suffix in LOSSY else pixels
    kind = STORED.get(FORMATS[suffix])
    if kind is None:
        return pixels
    top = np.float32(np.iinfo(kind).max)
    return np.clip(pixels * top + np.float32(0.5), 0, top).astype(kind)


@dataclass
class Poster:
    """A tiled render's result: the tiles finished and those missing (1-based numbers)."""

    done: list[int]
    missing: list[int]
    seconds: float


class Strips:
    """Finished tiles, in any order, into the file's rows: a row of tiles (a strip) goes in as
    scanlines once all its tiles are in and every strip above it is written; until then its
    tiles are held here, in the file's pixel type. finish() writes the strips left, their
    missing tiles black and transparent."""

    def __init__(self, out: Any, grid: list[tiles.Tile], width: int, suffix: str) -> None:
        self.out, self.width = out, width
        self.blank = file_pixels(np.zeros((1, 1, 4), np.float32), suffix)
        self.strips = {y: [t for t in grid if t.y == y] for y in sorted({t.y for t in grid})}
        self.waiting = list(self.strips)  # the strips not written, top first
        self.held: dict[int, np.ndarray] = {}
        self.filled = dict.fromkeys(self.strips, 0)
        self.done: list[int] = []
        self.written = 0
        """Tiles in the strips written so far."""

    def add(self, tile: tiles.Tile, pixels: np.ndarray) -> None:
        """Place a finished tile's pixels (file_pixels) and write the strips now complete."""
        if tile.y not in self.held:
            shape = (tile.height, self.width, self.blank.shape[2])
            self.held[tile.y] = np.zeros(shape, self.blank.dtype)
        self.held[tile.y][:, tile.x : tile.x + tile.width] = pixels
        self.filled[tile.y] += 1
        self.done.append(tile.index + 1)
        while self.waiting and self.filled[self.waiting[0]] == len(self.strips[self.waiting[0]]):
            self._write(self.waiting.pop(0))

    def missing(self) -> list[int]:
        """The tiles (numbered from 1) not added, in file order."""
        added = set(self.done)
        tiles_in_order = (t for row in self.strips.values() for t in row)
        return [t.index + 1 for t in tiles_in_order if t.index + 1 not in added]

    def finish(self) -> None:
        """Write the strips not written yet (a run stopped early: tiles missing)."""
        while self.waiting:
            self._write(self.waiting.pop(0))

    def _write(self, y: int) -> None:
        """Write strip y's scanlines (zeros where a tile is missing) and let it go."""
        height = self.strips[y][0].height
        rows = self.held.pop(y, None)
        if rows is None:
            rows = np.zeros((height, self.width, self.blank.shape[2]), self.blank.dtype)
        if not self.out.write_scanlines(y, y + height, 0, rows):
            raise OutputError(f"scanlines {y}..: {self.out.geterror()}")
        self.written += len(self.strips[y])


@contextmanager
def poster_file(
    output: Path, plan: Plan, tile: tuple[int, int], meta: dict[str, object]
) -> Iterator[Strips]:
    """The output file opened for a poster of plan in tiles of size tile (a temporary file
    renamed over output when the block ends without an error), as Strips to add tiles to."""
    import OpenImageIO as oiio

    width, height = plan.size
    suffix = output.suffix.lower()
    grid = tiles.grid(plan.size, tile)
    with atomic_path(output) as tmp:
        meta = {**meta, "tiles": len(grid), "tile": f"{tile[0]}x{tile[1]}",
                "band": tiles.drawn_band(plan), "reach": tiles.reach(plan)}  # fmt: skip
        out = oiio.ImageOutput.create(str(tmp))
        spec = image_spec(output, width, height, 3 if suffix in LOSSY else 4, meta)
        if out is None or not out.open(str(tmp), spec):
            raise OutputError(f"{output}: cannot be written: {oiio.geterror()}")
        try:
            strips = Strips(out, grid, width, suffix)
            yield strips
            strips.finish()
        finally:
            out.close()


def open_tiles(backend: Backend, scene: PreparedScene, plan: Plan, tile: tuple[int, int]) -> None:
    """Open backend on the targets of plan's tiles of size tile (guard band included)."""
    band = tiles.guard_band(plan)
    buffer = tiles.buffer_size(plan.size, tile, band)
    backend.open(scene, tiles.tile_plan(plan, tiles.grid(plan.size, tile)[0], band, buffer))
    if backend.name == "moderngl":  # a tile is drawn through the whole image's viewport
        try:
            backend.check_size("image (the viewport tiles are drawn through)", plan.size)  # type: ignore[attr-defined]
        except BaseException:
            backend.close()
            raise


def render_poster(
    backend: Backend,
    plan: Plan,
    scene: PreparedScene,
    tile: tuple[int, int],
    output: Path,
    meta: dict[str, object],
    stop: StopRequests,
    progress: OnTile | None = None,
) -> Poster:
    """Render plan in tiles of size tile on backend (not open) and write output row by row."""
    grid = tiles.grid(plan.size, tile)
    started = time.perf_counter()
    open_tiles(backend, scene, plan, tile)
    try:
        with poster_file(output, plan, tile, meta) as strips:
            _tiles(backend, plan, grid, output.suffix.lower(), stop, strips, progress, started)
    finally:
        backend.close()
    return Poster(strips.done, strips.missing(), time.perf_counter() - started)


def _tiles(
    backend: Backend,
    plan: Plan,
    grid: list[tiles.Tile],
    suffix: str,
    stop: StopRequests,
    strips: Strips,
    progress: OnTile | None,
    started: float,
) -> None:
    """Render the grid's tiles in order into strips, until a stop signal."""
    band = tiles.guard_band(plan)
    stop.deferred = True
    for t in grid:
        if stop.signum is not None:
            break

        def frame(j: int, number: int = t.index + 1) -> None:
            if progress is not None:
                elapsed = time.perf_counter() - started
                progress(TileProgress(number, len(grid), j, plan.frames, elapsed))

        pixels = tiles.render_tile(backend, plan, t, band, None, frame)
        strips.add(t, file_pixels(pixels, suffix))  # encoded: 1 copy


def refusal(pipeline: Pipeline, plan: Plan, extras: dict[str, bool]) -> str | None:
    """Why this render cannot be tiled (extras: the render's options that need the whole
    image, by name, True when asked for), or None."""
    asked = [name for name, on in extras.items() if on]
    if pipeline.frames == "auto":
        asked.append("frames: auto")
    if pipeline.output.legend in ("right", "bottom"):
        asked.append(f"output.legend: {pipeline.output.legend}")
    if asked:
        return f"a tiled render has no whole image for {', '.join(asked)}"
    return tiles.refusal(plan)


@dataclass(frozen=True)
class Job:
    """A render that runs in tiles: its plan, scene, backend (not open) and tile size."""

    plan: Plan
    scene: PreparedScene
    backend: Backend
    tile: tuple[int, int]
    spec: str | list[str]
    """The backend preferences backend was started from (what a cluster's workers start)."""


def tiled_layout(
    pipeline: Pipeline, backend: str | list[str] | None, extras: dict[str, bool]
) -> tuple[PreparedScene | None, Job | None]:
    """The prepared scene (for the untiled render to reuse) and the tiled job, or None when
    the render runs untiled (see layout); a PipelineError when tiles are needed but refused."""
    from mfpipe.caller_warnings import Attributed
    from mfpipe.plan import make_plan
    from mfpipe.plugins import create
    from mfpipe.prepare import prepare_scene

    if pipeline.output.tile == "none":
        return None, None
    with Attributed():
        scene = prepare_scene(pipeline.scene)
    chosen = create(backend or pipeline.backends)
    with warnings.catch_warnings():  # the render's own plan gives them
        warnings.simplefilter("ignore")
        plan = make_plan(pipeline, scene)
    tile = layout(pipeline, scene, plan, chosen)
    if tile is None:
        return scene, None
    reason = refusal(pipeline, plan, extras)
    if reason is not None:
        raise PipelineError("tiled render", [f"output.tile: {reason}"])
    with Attributed():
        plan = make_plan(pipeline, scene)
    return scene, Job(plan, scene, chosen, tile, backend or pipeline.backends)
