"""Tiled rendering (mfpipe.tiles, mfpipe.poster): tiles give the untiled image's pixels.

The default pipeline (all four effects) at 320x180 in 64x64 tiles: tile borders cross boxes
and the ground where SSAO is dark, and the guard band carries SSAO's samples across them.
warp draws a tile with the image's window coordinates and planes: bit-identical. moderngl
(llvmpipe) sets up its planes relative to the target's origin, so interpolated values differ
in the last bits and a discontinuous test (a shadow map compare, a coverage, SSAO's rounding
of a sample offset) flips on a few pixels: bounded by one frame of one pixel (1 / n) there,
on at most 0.1 % of the pixels, exact to 1e-6 elsewhere.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from mfpipe import poster, tiles
from mfpipe.default import default_pipeline
from mfpipe.errors import PipelineError
from mfpipe.imageio import read_image
from mfpipe.plugins import create
from mfpipe.render_file import render_to_file
from mfpipe.scheduler import Renderer
from mfpipe.stop_signals import StopRequests

SIZE, TILE, FRAMES = (1280, 720), (256, 256), 3


@pytest.fixture(scope="module")
def untiled() -> dict[str, tuple[np.ndarray, np.ndarray, Renderer]]:
    """Each backend's untiled multi-frame and obscurance, rendered once."""
    return {}


def _untiled(backend: str, cache: dict) -> tuple[np.ndarray, np.ndarray, object, object]:
    """The untiled image, its ao, plan and scene (cached per backend)."""
    if backend not in cache:
        with Renderer(default_pipeline(), backend, frames=FRAMES, size=SIZE) as r:
            r.run()
            cache[backend] = (r.image(), r.image("ao"), r.plan, r.scene)
    return cache[backend]


def _tiled(backend: str, plan: object, scene: object, band: int) -> np.ndarray:
    """The image assembled from render_tile of every tile."""
    grid = tiles.grid(SIZE, TILE)
    buffer = tiles.buffer_size(SIZE, TILE, band)
    chosen = create(backend)
    chosen.open(scene, tiles.tile_plan(plan, grid[0], band, buffer))  # type: ignore[arg-type]
    image = np.zeros((SIZE[1], SIZE[0], 4), np.float32)
    try:
        for t in grid:
            pixels = tiles.render_tile(chosen, plan, t, band)  # type: ignore[arg-type]
            image[t.y : t.y + t.height, t.x : t.x + t.width] = pixels
    finally:
        chosen.close()
    return image


def test_tiles_give_the_untiled_image(backend: str, untiled: dict) -> None:
    image, ao, plan, scene = _untiled(backend, untiled)
    band = tiles.guard_band(plan)  # type: ignore[arg-type]
    assert band == tiles.reach(plan) > 0  # type: ignore[arg-type]
    (tw, th), (width, height) = TILE, SIZE
    corners = [(y, x) for y in range(th, height, th) for x in range(tw, width, tw)]
    darkest = min(float(ao[y - 3 : y + 3, x - 3 : x + 3].min()) for y, x in corners)
    assert darkest < 0.6, "no tile corner lies where SSAO is dark"
    tiled = _tiled(backend, plan, scene, band)
    assert np.array_equal(tiled, image)


@pytest.mark.warp
def test_without_the_guard_band_ssao_seams_show(untiled: dict) -> None:
    image, _, plan, scene = _untiled("warp", untiled)
    seams = np.abs(_tiled("warp", plan, scene, 0) - image).max(axis=2) > 1e-3
    assert seams.any()
    rows, cols = np.nonzero(seams)
    reach = tiles.reach(plan)  # type: ignore[arg-type]
    th, tw = TILE[1], TILE[0]
    near_border = (np.minimum(rows % th, th - 1 - rows % th) < reach) | (
        np.minimum(cols % tw, tw - 1 - cols % tw) < reach
    )
    assert near_border.all()


def test_grid_and_windows_cover_the_image() -> None:
    grid = tiles.grid((100, 70), (32, 32))
    assert [(t.x, t.y, t.width, t.height) for t in grid[:4]] == [
        (0, 0, 32, 32), (32, 0, 32, 32), (64, 0, 32, 32), (96, 0, 4, 32)
    ]  # fmt: skip
    assert sum(t.width * t.height for t in grid) == 100 * 70
    buffer = tiles.buffer_size((100, 70), (32, 32), 10)
    assert buffer == (52, 52)
    for t in grid:
        x, y = tiles.window((100, 70), t, 10, buffer)
        bottom = 70 - t.y - t.height
        assert 0 <= x <= t.x and x + buffer[0] >= t.x + t.width
        assert 0 <= y <= bottom and y + buffer[1] >= bottom + t.height
        assert x + buffer[0] <= 100 and y + buffer[1] <= 70


def test_cli_tiles_write_the_untiled_file_and_a_stop_leaves_tiles_out(
    backend: str, tmp_path
) -> None:
    pipeline = default_pipeline()
    whole = render_to_file(pipeline, tmp_path / "u.png", backend, 2, (96, 54))
    tiled_pipeline = pipeline.model_copy(
        update={"output": pipeline.output.model_copy(update={"tile": (32, 32)})}
    )
    written = render_to_file(tiled_pipeline, tmp_path / "t.png", backend, 2, (96, 54))
    assert written.complete and not written.missing_tiles
    a, meta = read_image(tmp_path / "t.png")
    b, _ = read_image(whole.output)
    assert np.array_equal(a, b) and meta["tiles"] == "6"
    for suffix in (".tif", ".exr", ".jpg"):  # the same bytes as write_image's in each type
        whole = render_to_file(pipeline, tmp_path / f"u{suffix}", backend, 2, (96, 54))
        render_to_file(tiled_pipeline, tmp_path / f"t{suffix}", backend, 2, (96, 54))
        assert np.array_equal(read_image(whole.output)[0], read_image(tmp_path / f"t{suffix}")[0])
    stop = StopRequests()

    def after_first(at: poster.TileProgress) -> None:
        if at.frame == at.frames:
            stop.signum = 2

    stopped = render_to_file(
        tiled_pipeline, tmp_path / "s.png", backend, 2, (96, 54), stop=stop,
        tile_progress=after_first,
    )  # fmt: skip
    assert stopped.signal == 2 and not stopped.complete
    assert stopped.missing_tiles == [2, 3, 4, 5, 6]
    s, _ = read_image(tmp_path / "s.png")
    assert np.array_equal(s[:32, :32], b[:32, :32])
    assert not s[:32, 32:].any() and not s[32:].any()  # black and transparent


@pytest.mark.warp
def test_auto_tiles_only_what_does_not_fit(monkeypatch: pytest.MonkeyPatch) -> None:
    pipeline = default_pipeline()
    scene, job = poster.tiled_layout(pipeline, "warp", {})
    assert job is None and scene is not None
    monkeypatch.setattr(poster, "HOST_SHARE", 0.0)  # nothing fits: tiles
    monkeypatch.setattr(poster, "TILE_BUDGET", 1 << 24)
    _, job = poster.tiled_layout(pipeline, "warp", {})
    assert job is not None and job.tile[0] % poster.TILE_STEP == 0
    with pytest.raises(PipelineError, match=r"output.tile: .*save_frames"):
        poster.tiled_layout(pipeline, "warp", {"save_frames": True})


@pytest.mark.warp
def test_a_band_narrower_than_ssao_reach_warns_once_naming_it(
    tmp_path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pipeline = default_pipeline()
    tiled = pipeline.model_copy(
        update={"output": pipeline.output.model_copy(update={"tile": (32, 32)})}
    )

    def notes(path: str) -> list[str]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            render_to_file(tiled, tmp_path / path, "warp", 1, (96, 54))
        return [str(w.message) for w in caught if "guard band" in str(w.message)]

    assert notes("exact.png") == []  # the band covers the reach at this size
    monkeypatch.setattr(tiles, "MAX_BAND", 2)
    (note,) = notes("short.png")
    found = re.search(r"reaches up to (\d+) pixels .* guard band of 2\b", note)
    assert found is not None and int(found[1]) > 2
    _, meta = read_image(tmp_path / "short.png")
    assert meta["band"] == "2" and meta["reach"] == found[1]
