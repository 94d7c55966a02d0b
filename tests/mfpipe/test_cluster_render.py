"""Multi-frames rendered in blocks on Dask: the serial image within mfpipe.blocks.bound, through
`--scheduler local:2` and through real `dask scheduler` and `dask worker` processes, one of
them killed mid-run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from mfpipe import blocks, load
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
