"""mfpipe.show in a notebook: the viewer's page in an iframe behind its token, refining to frame
n, side by side with a second show, stopped with its port freed; Result as a PNG; and a real
notebook run by nbclient on an ipykernel made for this interpreter.

The shows run in a fresh process (one per module, spawned): moderngl's one EGL context stays
current on the thread that made it, and earlier tests in this process render on the main thread,
while show renders on the viewer's render thread. A notebook's kernel is such a fresh process.
"""

from __future__ import annotations

import asyncio
import base64
import html
import io
import json
import multiprocessing
import re
import shutil
import socket
import sys
import threading
import urllib.error
import urllib.request
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import aiohttp
import nbformat
import numpy as np
import pytest
from IPython.core.formatters import DisplayFormatter
from nbclient import NotebookClient
from PIL import Image
from playwright import sync_api as playwright

import mfpipe
from mfpipe.viewer.view import render_thread
from tests.helpers import TWO_BOXES, boxes_pipeline, require_available, unavailable

FRAMES = 4
PIPELINE = boxes_pipeline(
    TWO_BOXES,
    frames=FRAMES,
    effects=[{"type": "antialiasing"}, {"type": "ssao", "radius": 0.6, "samples_per_frame": 4}],
)
IFRAME = re.compile(r'<iframe src="([^"]+)" width="(\d+)" height="(\d+)"')
URL = re.compile(r"http://127\.0\.0\.1:(\d+)/\?token=[\w-]{20,}")


@pytest.fixture(scope="module")
def fresh() -> Iterator[ProcessPoolExecutor]:
    """A new Python process (spawned, kept for the module) that runs the probes below."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=context) as pool:
        yield pool


def pixels(data: bytes) -> np.ndarray:
    """Decoded image bytes as an (H, W, 3) uint8 array."""
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def srgb8(image: np.ndarray) -> np.ndarray:
    """A linear RGBA image's colour as the 8-bit sRGB values a display gets (halves round up,
    as PNG files are written: np.round's half to even moves a level where x * 255 is k + 0.5)."""
    return (mfpipe.to_srgb(image)[..., :3] * 255.0 + 0.5).astype(np.uint8)


async def statuses(*urls: str) -> list[int | str]:
    """The HTTP status of a GET of each URL, or 'refused' where nothing listens."""
    out: list[int | str] = []
    async with aiohttp.ClientSession() as session:
        for url in urls:
            try:
                async with session.get(url) as response:
                    out.append(response.status)
            except aiohttp.ClientConnectorError:
                out.append("refused")
    return out


async def until_done(url: str) -> tuple[list[dict[str, Any]], bytes]:
    """The page's stream, acknowledged frame by frame up to frame n: each frame's metadata and
    the last frame's bytes."""
    ws_url = url.replace("/?", "/ws?").replace("http:", "ws:")
    metas: list[dict[str, Any]] = []
    async with aiohttp.ClientSession() as session, session.ws_connect(ws_url) as ws:
        while not metas or metas[-1]["frame"] < metas[-1]["frames"]:
            if metas:
                await ws.send_json({"type": "ack"})
            meta = json.loads(await ws.receive_str(timeout=60))
            while meta["type"] != "frame":  # the view's state (controls, file status)
                meta = json.loads(await ws.receive_str(timeout=60))
            metas.append(meta)
            data = await ws.receive_bytes(timeout=60)
    return metas, data


def probe_page(backend: str) -> dict[str, Any]:
    """In the fresh process: show PIPELINE, load its page with, without and with a wrong token,
    follow its stream to frame n, and compare the shown image with a fresh render."""
    shown = mfpipe.show(PIPELINE, backend)
    try:
        base = shown.url.split("?")[0]
        codes = asyncio.run(statuses(shown.url, base, base + "?token=guess"))
        metas, last = asyncio.run(until_done(shown.url))
        image = shown.image()
        fresh = render_thread().submit(lambda: mfpipe.render(PIPELINE, backend).image).result()
        formats = DisplayFormatter().format(shown)[0]
        return {
            "url": shown.url,
            "html": shown._repr_html_(),
            "codes": codes,
            "metas": metas,
            "last": last,
            "image": image,
            "fresh": fresh,
            "formats": sorted(formats),
            "png": shown._repr_png_(),
            "threads": [t.name for t in threading.enumerate()],
        }
    finally:
        shown.stop()


def probe_two(backend: str) -> dict[str, Any]:
    """In the fresh process: two shows of two sizes at once, each streamed to frame n, and one
    show's token tried on the other's port."""
    first = mfpipe.show(PIPELINE, backend)
    second = mfpipe.show(PIPELINE, backend, size=(32, 24))
    try:
        crossed = second.url.split("?")[0] + "?" + first.url.split("?")[1]
        codes = asyncio.run(statuses(first.url, second.url, crossed))
        streams = [asyncio.run(until_done(s.url))[0][-1] for s in (first, second)]
        return {
            "urls": [first.url, second.url],
            "htmls": [first._repr_html_(), second._repr_html_()],
            "codes": codes,
            "lasts": streams,
            "shapes": [first.image().shape, second.image().shape],
            "loops": [t.name for t in threading.enumerate()].count("mfpipe-show"),
        }
    finally:
        first.stop()
        second.stop()


def probe_stop(backend: str) -> dict[str, Any]:
    """In the fresh process: show twice, stop the first (twice: no error), then what answers on
    its port and on the second's, whether its port can be bound again, what image() says."""
    first, second = mfpipe.show(PIPELINE, backend), mfpipe.show(PIPELINE, backend)
    try:
        first.stop()
        first.stop()
        codes = asyncio.run(statuses(first.url, second.url))
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", first.port))  # raises if the port were still taken
        try:
            first.image()
            error = ""
        except RuntimeError as exc:
            error = str(exc)
        return {
            "codes": codes,
            "error": error,
            "html": first._repr_html_(),
            "renderer": first.view.renderers,
        }
    finally:
        second.stop()


def probe_after_main_thread_render() -> str:
    """In a fresh process: render with moderngl on the main thread, then show with moderngl;
    the error show raises (none: '')."""
    mfpipe.render(PIPELINE, "moderngl")
    try:
        mfpipe.show(PIPELINE, "moderngl").stop()
    except mfpipe.BackendUnavailable as exc:
        return str(exc)
    return ""


def probe_render_after_show() -> str:
    """In a fresh process: show with moderngl, then render with moderngl on the main thread;
    the error render raises (none: '')."""
    shown = mfpipe.show(PIPELINE, "moderngl")
    try:
        mfpipe.render(PIPELINE, "moderngl")
    except mfpipe.BackendUnavailable as exc:
        return str(exc)
    finally:
        shown.stop()
    return ""


@pytest.mark.slow
@pytest.mark.parametrize(
    ("probe", "owner", "caller"),
    [
        (probe_after_main_thread_render, "MainThread", "mfpipe-render"),
        (probe_render_after_show, "mfpipe-render", "MainThread"),
    ],
)
def test_moderngl_on_a_second_thread_says_why(probe: Any, owner: str, caller: str) -> None:
    """moderngl used on one thread first (mfpipe.render in a kernel, or a show): using it on
    another says which thread holds the EGL context and what to do, not a driver limit of 0."""
    require_available("moderngl")
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        error = pool.submit(probe).result(timeout=180)
    assert f"current on thread '{owner}" in error and caller in error and "warp" in error


_KEPT: list[Any] = []
"""In the fresh process: the shows that start_show keeps until stop_kept."""


def start_show(backend: str) -> str:
    """In the fresh process: show PIPELINE and keep it running; its HTML."""
    _KEPT.append(mfpipe.show(PIPELINE, backend))
    return _KEPT[-1]._repr_html_()


def stop_kept() -> None:
    """In the fresh process: stop the shows start_show kept."""
    while _KEPT:
        _KEPT.pop().stop()


@pytest.mark.slow
@pytest.mark.browser
def test_iframe_refines_in_a_browser(
    fresh: ProcessPoolExecutor, backend: str, tmp_path: Path
) -> None:
    """The HTML a notebook puts in its output, opened in headless system Chromium: the framed
    page connects and refines to frame n at the image's size (look at tmp_path/notebook.png)."""
    browser_path = shutil.which("chromium") or shutil.which("chromium-browser")
    if browser_path is None:
        unavailable("no system Chromium (apt-get install chromium)")
    output = fresh.submit(start_show, backend).result(timeout=180)
    try:
        notebook = tmp_path / "notebook.html"
        notebook.write_text(f"<!doctype html><html><body>{output}</body></html>")
        with playwright.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=browser_path, headless=True)
            try:
                page = browser.new_page(viewport={"width": 600, "height": 300})
                page.goto(notebook.as_uri())
                framed = page.frame_locator("iframe")
                framed.locator("#image").wait_for(timeout=60_000)
                inner = page.frames[1]
                inner.wait_for_function(f"window.mfpipe.frame === {FRAMES}", timeout=60_000)
                page.screenshot(path=tmp_path / "notebook.png")
                box = framed.locator("#image").bounding_box()
                assert box is not None and (box["width"], box["height"]) == (64, 48)
                assert backend in framed.locator("#status").inner_text()
            finally:
                browser.close()
    finally:
        fresh.submit(stop_kept).result(timeout=60)


def test_show_serves_the_page_behind_its_token_to_frame_n(
    fresh: ProcessPoolExecutor, backend: str
) -> None:
    """show() displays as an iframe of the page's 127.0.0.1 URL with its token, sized from the
    pipeline's 64 x 48 (and PNG where HTML is not shown); the URL answers 200, without its token
    or with another 403; the page's stream reaches frame n on the backend, and at rest its PNG,
    image() and _repr_png_ are all the same picture as a fresh render's, bit for bit; one loop
    thread serves the shows."""
    got = fresh.submit(probe_page, backend).result(timeout=180)
    src, width, height = IFRAME.search(got["html"]).groups()  # type: ignore[union-attr]
    assert html.unescape(src) == got["url"] and URL.fullmatch(got["url"])
    assert (int(width), int(height)) == (64, 48)
    assert got["formats"] == ["image/png", "text/html", "text/plain"]
    assert got["codes"] == [200, 403, 403]
    metas = got["metas"]
    assert metas[-1]["frame"] == FRAMES and metas[-1]["format"] == "png"
    assert {m["backend"] for m in metas} == {backend}
    assert np.array_equal(got["image"], got["fresh"])
    assert got["png"] == got["last"]
    assert np.array_equal(pixels(got["png"]), srgb8(got["fresh"]))
    assert got["threads"].count("mfpipe-show") == 1


def test_two_shows_serve_side_by_side(fresh: ProcessPoolExecutor, backend: str) -> None:
    """Two shows at once (one loop thread): two ports and tokens, each page answers and refines
    to frame n at its own size; one show's token does not open the other."""
    got = fresh.submit(probe_two, backend).result(timeout=180)
    ports = [URL.fullmatch(url).group(1) for url in got["urls"]]  # type: ignore[union-attr]
    assert ports[0] != ports[1]
    assert got["codes"] == [200, 200, 403]
    lasts = [(m["frame"], m["size"]) for m in got["lasts"]]
    assert lasts == [(FRAMES, [64, 48]), (FRAMES, [32, 24])]
    assert got["shapes"] == [(48, 64, 4), (24, 32, 4)]
    assert 'width="32" height="24"' in got["htmls"][1] and got["loops"] == 1


def test_stop_frees_the_port_and_keeps_the_other(fresh: ProcessPoolExecutor, backend: str) -> None:
    """After stop() (twice is fine) nothing listens on its port and it can be bound again, its
    renderer is closed, image() says it was stopped; the other show still answers."""
    got = fresh.submit(probe_stop, backend).result(timeout=180)
    assert got["codes"] == ["refused", 200]
    assert got["renderer"] is None and "stopped" in got["error"] and "stopped" in got["html"]


def test_result_displays_as_png(backend: str) -> None:
    """IPython's display of a Result is a PNG (besides text) of the image's sRGB values."""
    result = mfpipe.render(PIPELINE, backend)
    formats = DisplayFormatter().format(result)[0]
    assert set(formats) == {"image/png", "text/plain"}
    shown = np.asarray(Image.open(io.BytesIO(formats["image/png"])).convert("RGB"))
    assert np.array_equal(shown, srgb8(result.image))


@pytest.fixture
def kernel(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """A kernel spec of this interpreter's ipykernel in tmp_path (a fresh CI machine has none
    installed), with Jupyter's and IPython's own files there too; its name."""
    spec = tmp_path / "kernels" / "mfpipe-test"
    spec.mkdir(parents=True)
    argv = [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"]
    spec.joinpath("kernel.json").write_text(
        json.dumps({"argv": argv, "display_name": "mfpipe test", "language": "python"})
    )
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    return "mfpipe-test"


@pytest.mark.slow
def test_notebook_shows_the_viewer(kernel: str, tmp_path: Path, backend: str) -> None:
    """A notebook run by nbclient: the cell that calls mfpipe.show outputs HTML with an iframe
    whose URL answers 200 while the kernel runs, and a PNG of 64 x 48; after the cell that stops
    it, the URL is refused."""
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell(
            f"import mfpipe\nshown = mfpipe.show({PIPELINE!r}, backend={backend!r})\nshown"
        ),
        nbformat.v4.new_code_cell("shown.stop()"),
    ]
    client = NotebookClient(
        nb, kernel_name=kernel, timeout=60, resources={"metadata": {"path": str(tmp_path)}}
    )
    with client.setup_kernel():
        client.execute_cell(nb.cells[0], 0)
        (result,) = [o for o in nb.cells[0].outputs if o["output_type"] == "execute_result"]
        found = IFRAME.search(result["data"]["text/html"])
        assert found is not None, result["data"]
        url = html.unescape(found.group(1))
        assert URL.fullmatch(url)
        with urllib.request.urlopen(url, timeout=30) as response:
            assert response.status == 200
        assert pixels(base64.b64decode(result["data"]["image/png"])).shape == (48, 64, 3)
        client.execute_cell(nb.cells[1], 1)
        with pytest.raises(urllib.error.URLError):  # the kernel runs on, the view is stopped
            urllib.request.urlopen(url, timeout=30)
