"""Naming a scheduler (mfpipe.cluster), splitting a multi-frame into blocks and the bound of
their merge against the serial compensated accumulation (mfpipe.blocks), without a backend."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mfpipe import blocks, cluster, load
from mfpipe.conventions import compensated_blend
from mfpipe.default import default_pipeline
from mfpipe.scheduler import with_overrides
from tests.helpers import banner_server


def test_a_scheduler_is_local_local_n_or_an_address() -> None:
    assert cluster.parse_scheduler("local") == cluster.Scheduler(None, cluster.LOCAL_WORKERS)
    assert cluster.parse_scheduler("local:3") == cluster.Scheduler(None, 3)
    assert str(cluster.parse_scheduler("local:3")) == "local:3"
    assert cluster.parse_scheduler("tcp://h:8786") == cluster.Scheduler("tcp://h:8786")
    for bad in ("local:0", "local:two", "local:-1", " "):
        with pytest.raises(cluster.SchedulerError, match="local, local:N") as caught:
            cluster.parse_scheduler(bad)
        assert "\n" not in str(caught.value)


@pytest.mark.parametrize("reply", [b"SSH-2.0-OpenSSH_9.6\r\n" * 4, b""], ids=["banner", "silent"])
def test_an_address_where_no_scheduler_answers_is_one_line(reply: bytes, monkeypatch) -> None:
    """A server that sends a banner (Dask would read a frame length of exabytes from it) or
    says nothing (Dask would wait for ever) is refused in one line naming the address."""
    monkeypatch.setattr(cluster, "CONNECT_SECONDS", 1.0)
    address, done = banner_server(reply)
    try:
        with pytest.raises(cluster.SchedulerError) as caught:
            cluster.checked(address)
    finally:
        done.set()
    message = str(caught.value)
    assert message.startswith(f"scheduler {address}: no Dask scheduler answers there (")
    assert "\n" not in message


def test_a_dask_scheduler_passes_the_check() -> None:
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=0, processes=False, protocol="tcp://", dashboard_address=":0"
    ) as local:
        assert cluster.checked(local.scheduler_address).address == local.scheduler_address


def test_render_refuses_a_bad_scheduler_in_one_line(capsys, monkeypatch) -> None:
    from mfpipe.cli import main

    with pytest.raises(SystemExit) as exited:
        main(["render", "--scheduler", "local:0"])
    assert exited.value.code == 2 and "'0' is no worker count" in capsys.readouterr().err
    monkeypatch.setattr(cluster, "CONNECT_SECONDS", 1.0)
    address, done = banner_server(b"HTTP/1.1 400 Bad Request\r\n\r\n" * 8)
    try:
        code = main(["render", "--scheduler", address, "-q", "--frames", "2"])
    finally:
        done.set()
    err = capsys.readouterr().err.strip()
    assert code == 2 and err == err.splitlines()[0]
    assert err.startswith(f"mfpipe render: scheduler {address}: no Dask scheduler")


def test_what_blocks_cannot_reproduce_is_refused(tmp_path) -> None:
    from mfpipe.render_file import render_to_file

    base = default_pipeline()
    with pytest.raises(blocks.BlockError, match="frames: auto decides frame by frame"):
        blocks.refuse(with_overrides(base, frames="auto"))
    data = base.model_dump()
    data["accumulation"]["format"] = "rgba16f"
    half = load(data)
    with pytest.raises(blocks.BlockError, match=r"needs accumulation\.format rgba32f"):
        blocks.refuse(half)
    with pytest.raises(blocks.BlockError, match="save_frames, profile needs the serial"):
        render_to_file(base, tmp_path / "a.png", save_frames=[2], profile=True, scheduler="local")


@pytest.mark.parametrize("n", [1, 5, 31, 32, 33, 1000])
def test_blocks_cover_the_frames_in_order_and_depend_on_n_alone(n: int) -> None:
    split = blocks.split(n)
    assert split[0][0] == 0 and split[-1][1] == n and len(split) == min(n, blocks.MAX_BLOCKS)
    assert all(a[1] == b[0] for a, b in itertools.pairwise(split))
    sizes = {stop - start for start, stop in split}
    assert max(sizes) - min(sizes) <= 1 and min(sizes) >= 1


def _serial(frames: np.ndarray) -> np.ndarray:
    """What the backends accumulate: conventions.compensated_blend, weights 1 / (i + 1)."""
    acc = residual = np.zeros(frames.shape[1:], np.float32)
    for i, frame in enumerate(frames):
        acc, residual = compensated_blend(acc, residual, frame, 1.0 / (i + 1))
    return acc


def _merged(frames: np.ndarray) -> blocks.Merged:
    """The blocks' float64 sums of the frames, merged in order."""
    merged = blocks.Merged()
    for start, stop in blocks.split(len(frames)):
        part = frames[start:stop]
        sums = part.astype(np.float64).sum(axis=0)
        merged.add(blocks.Partial(start, stop, sums, float(np.abs(part).max()), [], "model"))
    return merged


@pytest.mark.parametrize(
    "kind", ["uniform", "bimodal", "tiny-on-large", "negative", "constant"], ids=str
)
def test_the_merge_is_within_the_bound_of_the_serial_accumulation(kind: str) -> None:
    """The bound of mfpipe.blocks holds against the numpy model of the backends' compensated
    accumulation, for frames that make its roundings large: values of every magnitude, 0 or
    1 per frame (coverage), a small term on a large one, signs, a constant (exact)."""
    rng = np.random.default_rng(7)
    n, shape = 200, (4096,)
    frames = {
        "uniform": lambda: rng.random((n, *shape)),
        "bimodal": lambda: (rng.random((n, *shape)) < 0.3).astype(float),
        "tiny-on-large": lambda: 1.0 + rng.random((n, *shape)) * 2.0**-20,
        "negative": lambda: rng.normal(0.0, 3.0, (n, *shape)),
        "constant": lambda: np.full((n, *shape), 0.3),
    }[kind]().astype(np.float32)
    merged = _merged(frames)
    serial, image = _serial(frames), merged.image()
    difference = np.abs(serial.astype(np.float64) - image)
    bound = merged.bound()
    assert (difference <= bound).all(), (difference / bound).max()
    if kind == "constant":
        assert (serial == image).all()


def test_blocks_merge_only_in_order() -> None:
    merged = blocks.Merged()
    with pytest.raises(ValueError, match=r"block 2\.\.4 after 0 frames"):
        merged.add(blocks.Partial(2, 4, np.zeros(1), 0.0, [], "model"))
    merged.add(blocks.Partial(0, 2, np.zeros(1), 0.0, [], "moderngl"))
    with pytest.raises(blocks.BlockError, match="on moderngl and on warp"):
        merged.add(blocks.Partial(2, 4, np.zeros(1), 0.0, [], "warp"))
