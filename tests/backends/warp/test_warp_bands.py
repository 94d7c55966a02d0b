"""warp on the CPU: the split into row bands and threads never changes a byte.

The CPU launcher runs kernels in row bands from a thread pool (warp's CPU launches are not
thread-safe across bands that write the same element, so bands never share one), and the
rasterizer draws every triangle piece of a band in one thread's loop (raster.rasterize_band).
These are warp's own launch paths, so the tests run on warp alone: renders with 1 to 3 threads
and 1 to 5 bands per thread, repeated, give the same bytes, and the band loop fills the same
visibility buffer and depth map as the one-thread-per-piece kernel that CUDA runs.
"""

from __future__ import annotations

import os
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

import mfpipe
from tests.helpers import require_available

ROOT = Path(__file__).parents[3]
SIZE, FRAMES = (160, 90), 3
READS = ("accumulated", "frame", "depth", "normal", "ao", "shadow_map")


@pytest.fixture(autouse=True)
def _warp() -> None:
    require_available("warp")


def render(threads: int, bands: int, monkeypatch: pytest.MonkeyPatch) -> dict[str, bytes]:
    """The default city with every effect on `threads` launch threads, `bands` row bands per
    thread in the rasterizer: the bytes of each readable buffer after FRAMES frames."""
    from mfpipe_warp import context, raster

    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(threads)), raising=False)
    monkeypatch.setattr(raster, "BANDS_PER_WORKER", bands)
    pipeline = mfpipe.load(ROOT / "mfpipe" / "default.yaml")
    renderer = mfpipe.Renderer(pipeline, "warp", frames=FRAMES, size=SIZE)
    with renderer:
        assert renderer.backend.launcher.workers == min(threads, context.MAX_WORKERS)
        renderer.run()
        images = {what: renderer.image(what).tobytes() for what in READS}
    monkeypatch.undo()
    return images


def test_threads_and_bands_do_not_change_a_byte(monkeypatch: pytest.MonkeyPatch) -> None:
    """1, 2 and 3 threads with 1, 2 and 5 bands each, and the same split three times, all
    give the one-thread, one-band bytes."""
    reference = render(1, 1, monkeypatch)
    for threads, bands in [(2, 1), (2, 2), (3, 5), (2, 2), (2, 2)]:
        assert render(threads, bands, monkeypatch) == reference, (threads, bands)


@pytest.mark.parametrize("depth_only", [False, True])
def test_band_loop_fills_what_a_thread_per_piece_fills(depth_only: bool) -> None:
    """raster.rasterize_band over uneven bands = raster.rasterize with a thread per piece and
    band (the CUDA launch, run here on the CPU), for the G-buffer keys and a depth map."""
    import warp as wp

    from mfpipe_warp import raster

    pipeline = mfpipe.load(ROOT / "mfpipe" / "default.yaml")
    renderer = mfpipe.Renderer(pipeline, "warp", frames=FRAMES, size=SIZE)
    with renderer:
        renderer.step(1)
        passes = renderer.backend.passes
        target = (passes["shadow"] if depth_only else passes["geometry"]).raster
        out = target.depths if depth_only else target.keys
        width, height = target.size
        counts = target.counts.numpy()
        pieces = [(k * target.capacity, int(n)) for k, n in enumerate(counts) if n > 0]
        assert pieces
        targets = [target.keys, target.depths, int(depth_only)]
        origin = wp.vec2i(0, 0)  # the whole image

        def fill(launch) -> np.ndarray:
            out.fill_(0)
            for slot0, count in pieces:
                launch(slot0, count)
            return out.numpy().copy()

        band = 7  # rows per thread of the per-piece kernel: not a divisor of the height
        per_piece = fill(lambda slot0, count: wp.launch(
            raster.rasterize, dim=(count, -(-height // band)),
            inputs=[target.tris, slot0, width, origin, 0, band, height, *targets], device="cpu"))
        edges = [0, height // 3, height // 3 + 1, height // 2, height]  # uneven, one a row
        looped = fill(lambda slot0, count: [wp.launch(
            raster.rasterize_band, dim=1,
            inputs=[target.tris, slot0, count, width, origin, a, b, *targets], device="cpu")
            for a, b in pairwise(edges)])
        assert np.count_nonzero(per_piece) > 0.3 * per_piece.size
        np.testing.assert_array_equal(looped, per_piece)
