"""Multi-frames rendered in blocks on Dask: the serial image within mfpipe.blocks.bound, through
`--scheduler local:2` and through real `dask scheduler` and `dask worker` processes, one of
them killed mid-run."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from mfpipe import blocks, load, tiles
from mfpipe.cluster_render import render_on_cluster
from mfpipe.imageio import read_image
from mfpipe.scheduler import Renderer
from mfpipe_schemas import Pipeline
from tests.helpers import boxes_pipeline

EFFECTS = [{"type": t} for t in ("antialiasing", "soft_shadows", "ssao", "depth_of_field")]
BOXES = [
    {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2, "color": "#1b9e77"},
    {"x": 1.5, "y": 0.5, "width": 1, "depth": 1, "height": 1, "color": "#d95f02"},
]


def pipeline(frames: int, size: tuple[int, int] = (64, 48)) -> Pipeline:
    """Two boxes with every effect (each one varies per frame)."""
    data = boxes_pipeline(BOXES, effects=EFFECTS, frames=frames)
    data["output"] = {"size": list(size)}
    return load(data)


def serial(p: Pipeline, backend: str) -> np.ndarray:
    """The serial multi-frame of p."""
    with Renderer(p, backend, check_agreement=False) as renderer:
        renderer.run()
        return renderer.image()


def assert_within_bound(image: np.ndarray, reference: np.ndarray, merged: blocks.Merged) -> None:
    """image (the blocks merged) is reference (serial) within the bound of mfpipe.blocks."""
    bound = blocks.bound(image, merged.peak, merged.frames)
    difference = np.abs(image.astype(np.float64) - reference)
    assert (difference <= bound).all(), (difference.max(), (difference / bound).max())


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["moderngl", "warp"])
def test_local_2_gives_the_serial_image_within_the_bound(tmp_path: Path, backend: str) -> None:
    """`mfpipe render --scheduler local:2` writes the merged image (EXR, float32): bit for bit
    the one render_on_cluster returns (the split depends on n alone), and that is the serial
    image within the bound."""
    from mfpipe.cli import main

    p = pipeline(12)
    out = tmp_path / "a.exr"
    path = tmp_path / "p.json"
    path.write_text(p.model_dump_json())
    args = ["render", str(path), "-o", str(out), "--backend", backend, "-q"]
    assert main([*args, "--scheduler", "local:2"]) == 0
    run = render_on_cluster(p, "local:1", backend)
    assert run.complete and run.merged.frames == 12 and run.merged.backend == backend
    image = run.merged.image()
    written, meta = read_image(out)
    assert (written == image).all() and meta["frames"] == "12" and meta["backend"] == backend
    assert meta["scheduler"] == "local:2"
    assert_within_bound(image, serial(p, backend), run.merged)


def _start(command: list[str], log: Path) -> subprocess.Popen:
    """A dask CLI process of this interpreter, its output to log."""
    with log.open("w") as sink:
        return subprocess.Popen(
            [sys.executable, "-m", "dask", *command], stdout=sink, stderr=subprocess.STDOUT
        )


@pytest.fixture
def dask_processes(tmp_path: Path) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """A `dask scheduler` on 127.0.0.1 (a free port) and two one-thread `dask worker`s without
    nannies (killing one kills the worker); yields the address and the workers."""
    file = tmp_path / "scheduler.json"
    host = ["--host", "127.0.0.1"]
    scheduler = _start(
        ["scheduler", *host, "--port", "0", "--no-dashboard", "--scheduler-file", str(file)],
        tmp_path / "scheduler.log",
    )
    workers: list[subprocess.Popen] = []
    try:
        deadline = time.monotonic() + 120
        while not file.is_file() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(file.read_text())["address"]
        for w in range(2):
            workers.append(
                _start(
                    [
                        "worker",
                        "--scheduler-file",
                        str(file),
                        "--nthreads",
                        "1",
                        "--no-nanny",
                        *host,
                        "--no-dashboard",
                        "--name",
                        f"w{w}",
                    ],
                    tmp_path / f"worker{w}.log",
                )
            )
        from dask.distributed import Client

        with Client(address) as client:
            client.wait_for_workers(2, timeout=120)
        yield address, workers
    finally:
        for process in [*workers, scheduler]:
            if process.poll() is None:
                process.terminate()
                process.wait(30)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["warp"])
def test_a_worker_killed_mid_run_loses_no_frames(
    dask_processes, backend: str, tmp_path: Path
) -> None:
    """Through real scheduler and worker processes, one worker is killed (SIGKILL) once the
    first block is back: its blocks run again on the other, and the image is the serial one
    within the bound."""
    address, workers = dask_processes
    p = pipeline(24, (96, 64))
    killed_at: list[int] = []

    def progress(frames: int, seconds: list[float]) -> None:
        if not killed_at:
            os.kill(workers[0].pid, signal.SIGKILL)
            workers[0].wait(30)
            killed_at.append(frames)

    run = render_on_cluster(p, address, backend, progress=progress)
    log = (tmp_path / "scheduler.log").read_text()
    assert "Remove worker" in log and "name: w0" in log  # the scheduler saw it go mid-run
    assert killed_at and killed_at[0] < 24 and workers[0].returncode == -signal.SIGKILL
    assert run.complete and run.merged.frames == 24 and len(run.merged.seconds) == 24
    assert_within_bound(run.merged.image(), serial(p, backend), run.merged)


@pytest.mark.parametrize("backend", ["warp"])
def test_a_stop_writes_the_blocks_merged_so_far(tmp_path: Path, backend: str) -> None:
    """A stop request during a cluster render ends it after the next block: the file holds the
    mean of the blocks merged in order so far, marked interrupted, as a serial render stopped
    there would."""
    from mfpipe.render_file import render_to_file
    from mfpipe.stop_signals import StopRequests

    p = pipeline(8)
    stop = StopRequests()

    def progress(frames: int, seconds: list[float]) -> None:
        stop.signum = signal.SIGINT

    out = tmp_path / "a.exr"
    written = render_to_file(p, out, backend, stop=stop, progress=progress, scheduler="local:1")
    assert written.signal == signal.SIGINT and not written.complete
    assert 1 <= written.frames < 8 and written.planned == 8
    image, meta = read_image(out)
    assert meta["interrupted"] == "yes" and meta["frames"] == str(written.frames)
    peak = 0.0
    with Renderer(p, backend, check_agreement=False) as renderer:
        while renderer.frame < written.frames:
            renderer.step()
            peak = max(peak, float(np.abs(renderer.image("frame")).max()))
        reference = renderer.image()
    difference = np.abs(image.astype(np.float64) - reference)
    assert (difference <= blocks.bound(image, peak, written.frames)).all()


def tiled(frames: int, size: tuple[int, int], tile: tuple[int, int]) -> Pipeline:
    """pipeline(frames, size) rendered in tiles of size tile."""
    p = pipeline(frames, size)
    return p.model_copy(update={"output": p.output.model_copy(update={"tile": tile})})


def serial_tiled(p: Pipeline, backend: str, out: Path) -> np.ndarray:
    """The serial tiled render of p (mfpipe.poster) as its file holds it."""
    from mfpipe.render_file import render_to_file

    assert render_to_file(p, out, backend).missing_tiles == []
    return read_image(out)[0]


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["moderngl", "warp"])
def test_tiles_on_local_2_give_the_serial_tiled_file(
    tmp_path: Path, backend: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mfpipe render --tile 32x32 --scheduler local:2` (each tile a task) writes the serial
    tiled render's pixels bit for bit, with the serial path's tile i/k progress line."""
    from mfpipe.cli import main

    p = tiled(4, (96, 64), (32, 32))
    path = tmp_path / "p.json"
    path.write_text(pipeline(4, (96, 64)).model_dump_json())
    out = tmp_path / "a.exr"
    args = ["render", str(path), "-o", str(out), "--backend", backend, "--tile", "32x32"]
    assert main([*args, "--scheduler", "local:2"]) == 0
    assert re.search(r"tile \d/6, frame 4/4, ETA \d+ s", capsys.readouterr().err)
    written, meta = read_image(out)
    assert meta["scheduler"] == "local:2" and meta["tiles"] == "6" and meta["backend"] == backend
    assert np.array_equal(written, serial_tiled(p, backend, tmp_path / "serial.exr"))


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["warp"])
def test_a_worker_killed_mid_run_loses_no_tiles(
    dask_processes, backend: str, tmp_path: Path
) -> None:
    """Through real scheduler and worker processes, one worker is killed (SIGKILL) once the
    first tile is back: its tiles in flight run again on the other, and the file is the serial
    tiled one, bit for bit."""
    from mfpipe.poster import TileProgress
    from mfpipe.render_file import render_to_file

    address, workers = dask_processes
    p = tiled(4, (96, 64), (16, 16))
    killed_at: list[int] = []

    def progress(at: TileProgress) -> None:
        if not killed_at:
            os.kill(workers[0].pid, signal.SIGKILL)
            workers[0].wait(30)
            killed_at.append(at.tile)

    out = tmp_path / "a.exr"
    written = render_to_file(p, out, backend, scheduler=address, tile_progress=progress)
    log = (tmp_path / "scheduler.log").read_text()
    assert "Remove worker" in log and "name: w0" in log  # the scheduler saw it go mid-run
    assert killed_at == [1] and workers[0].returncode == -signal.SIGKILL
    assert written.complete and written.missing_tiles == [] and written.frames == 4
    image = read_image(out)[0]
    assert np.array_equal(image, serial_tiled(p, backend, tmp_path / "serial.exr"))


@pytest.mark.parametrize("backend", ["warp"])
def test_a_stop_writes_the_tiles_finished(tmp_path: Path, backend: str) -> None:
    """A stop request during a tiled cluster render ends it when the next tile is back: the
    tiles finished hold the serial tiled pixels, the others are transparent and named."""
    from mfpipe.render_file import render_to_file
    from mfpipe.stop_signals import StopRequests

    p = tiled(2, (64, 48), (32, 16))
    stop = StopRequests()

    def progress(at: object) -> None:
        stop.signum = signal.SIGINT

    out = tmp_path / "a.exr"
    written = render_to_file(
        p, out, backend, stop=stop, scheduler="local:1", tile_progress=progress
    )
    assert written.signal == signal.SIGINT and not written.complete
    assert 1 <= len(written.missing_tiles) < 6 and written.missing_tiles[-1] == 6
    image = read_image(out)[0]
    reference = serial_tiled(p, backend, tmp_path / "serial.exr")
    for t in tiles.grid((64, 48), (32, 16)):
        got = image[t.y : t.y + t.height, t.x : t.x + t.width]
        want = (
            0
            if t.index + 1 in written.missing_tiles
            else reference[t.y : t.y + t.height, t.x : t.x + t.width]
        )
        assert np.array_equal(got, np.broadcast_to(want, got.shape))


class Scanlines:
    """A stand-in ImageOutput: the row ranges written, in order."""

    def __init__(self) -> None:
        self.rows: list[tuple[int, int]] = []

    def write_scanlines(self, start: int, stop: int, z: int, pixels: np.ndarray) -> bool:
        self.rows.append((start, stop))
        return True


def test_strips_write_rows_in_order_whatever_order_tiles_come_in() -> None:
    """Tiles coming back out of order are held until their strip and every strip above it are
    complete, then written top first; finish() writes the strips left, missing tiles blank."""
    from mfpipe.poster import Strips

    grid = tiles.grid((64, 48), (32, 16))  # 3 strips of 2 tiles
    out = Scanlines()
    strips = Strips(out, grid, 64, ".png")
    for index in (3, 2, 5):  # strip 1 complete, strip 0 not: nothing written yet
        strips.add(grid[index], np.full((16, 32, 4), index, np.uint8))
    assert out.rows == [] and sorted(strips.held) == [16, 32]
    strips.add(grid[0], np.zeros((16, 32, 4), np.uint8))
    assert out.rows == [] and strips.written == 0 and sorted(strips.held) == [0, 16, 32]
    strips.add(grid[1], np.zeros((16, 32, 4), np.uint8))
    assert out.rows == [(0, 16), (16, 32)] and sorted(strips.held) == [32] and strips.written == 4
    strips.finish()
    assert out.rows == [(0, 16), (16, 32), (32, 48)] and strips.held == {}
    assert strips.done == [4, 3, 6, 1, 2]
