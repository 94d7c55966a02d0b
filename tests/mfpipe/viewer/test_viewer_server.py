"""The viewer's server without a browser (aiohttp's test client): the token, the routes, the
frame stream with its acknowledgements, a drag drawn small and refined at rest, bad messages
answered with errors, and click to focus."""

from __future__ import annotations

import asyncio
import io
import json
import re
import signal
import subprocess
import sys
from collections.abc import Awaitable, Callable
from concurrent.futures import Executor, Future
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from aiohttp import ClientWebSocketResponse, WSServerHandshakeError
from aiohttp.test_utils import TestClient, TestServer
from PIL import Image

import mfpipe
from mfpipe.viewer import make_app
from mfpipe.viewer.frames import encode
from mfpipe.viewer.view import View
from tests.mfpipe.viewer.scenes import FRAMES, PIPELINE

TOKEN = "secret-token"
QUIET = 0.3
"""Seconds a test waits to see that no unacknowledged frame arrives."""


class Inline(Executor):
    """Runs each call at once in the calling thread. moderngl's one EGL context stays current on
    the thread that rendered first, the test process's main thread, so the View's renderer works
    there too (`mfpipe view` has its own render thread:
    tests/mfpipe/viewer/test_viewer_browser.py)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future:
        """A future already done with fn's result (or exception)."""
        future: Future = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as exc:
            future.set_exception(exc)
        return future


def served(backend: str, test: Callable[[TestClient, View], Awaitable[None]]) -> None:
    """Run test against a served View of PIPELINE on backend."""
    view = View(mfpipe.load(PIPELINE), backend, executor=Inline())

    async def main() -> None:
        async with TestClient(TestServer(make_app(view, TOKEN))) as client:
            await test(client, view)

    asyncio.run(main())


STATE = frozenset({"controls", "file_ok", "backends", "legend"})
"""Messages that tell a page the view's state (sent on connecting and when it changes)."""


async def next_frame(ws: ClientWebSocketResponse) -> tuple[dict[str, Any], bytes]:
    """The next frame's metadata and image bytes (state messages before it passed over)."""
    meta = json.loads(await ws.receive_str(timeout=60))
    while meta["type"] in STATE:
        if meta.get("bytes"):
            await ws.receive_bytes(timeout=60)
        meta = json.loads(await ws.receive_str(timeout=60))
    assert meta["type"] == "frame", meta
    return meta, await ws.receive_bytes(timeout=60)


async def frames_until_done(
    ws: ClientWebSocketResponse, got: list[tuple[dict[str, Any], bytes]] | None = None
) -> list[tuple[dict[str, Any], bytes]]:
    """Acknowledge each frame until frame n, after those already got (else the next one);
    every frame received."""
    got = got or [await next_frame(ws)]
    while got[-1][0]["frame"] < got[-1][0]["frames"]:
        await ws.send_json({"type": "ack"})
        got.append(await next_frame(ws))
    return got


def pixels(data: bytes) -> np.ndarray:
    """Decoded image bytes as an (H, W, 3) uint8 array."""
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"))


def test_token_and_routes(backend: str) -> None:
    """/ and /ws without the token or with a wrong one: 403; the page with it, its style and
    script inlined; its icon without it (it holds no secret); any other path (the page's own
    files by their package paths, a file of the repository) is not served."""

    async def test(client: TestClient, view: View) -> None:
        for path in ("/", "/?token=wrong", "/ws", "/ws?token=" + TOKEN[:-1]):
            assert (await client.get(path)).status == 403, path
        page = await client.get(f"/?token={TOKEN}")
        text = await page.text()
        assert page.status == 200 and "<title>mfpipe view</title>" in text
        assert "function connect()" in text and "#stage {" in text and "/* app." not in text
        for path in ("/favicon.ico", "/favicon.svg"):
            response = await client.get(path)
            assert response.status == 200 and response.content_type == "image/svg+xml", path
        for path in ("/app.js", "/static/index.html", "/pyproject.toml", "/../pyproject.toml"):
            assert (await client.get(f"{path}?token={TOKEN}")).status == 404, path
        headers = page.headers
        assert "frame-ancestors 'none'" in headers["Content-Security-Policy"]
        assert headers["Referrer-Policy"] == "no-referrer" and headers["Server"] == "mfpipe"
        evil = await client.get(f"/?token={TOKEN}", headers={"Host": "evil.example"})
        assert evil.status == 403
        with pytest.raises(WSServerHandshakeError) as refused:
            await client.ws_connect(f"/ws?token={TOKEN}", headers={"Origin": "http://evil.example"})
        assert refused.value.status == 403

    served(backend, test)


def test_stream_refines_to_n_and_waits_for_acks(backend: str) -> None:
    """Frames arrive one per acknowledgement, none unasked, each the newest done (accumulation
    does not wait for the page, so counts may skip) up to n; the last is PNG and equals a fresh
    render's image encoded the same way, bit for bit; the metadata names the backend."""

    async def test(client: TestClient, view: View) -> None:
        ws = await client.ws_connect(f"/ws?token={TOKEN}")
        first = await next_frame(ws)
        with pytest.raises(asyncio.TimeoutError):  # not acknowledged: nothing more comes
            await ws.receive(timeout=QUIET)
        rest = await frames_until_done(ws, [first])
        metas = [m for m, _ in rest]
        counts = [m["frame"] for m in metas]
        assert counts == sorted(set(counts)) and counts[0] >= 1 and counts[-1] == FRAMES
        assert {m["backend"] for m in metas} == {backend} and metas[-1]["format"] == "png"
        assert all(m["runs_on"] and m["ms"] > 0 for m in metas)
        expected = encode(mfpipe.render(PIPELINE, backend).image, "png")
        assert np.array_equal(pixels(rest[-1][1]), pixels(expected))
        await ws.close()

    served(backend, test)


def test_drag_is_drawn_small_then_refines_at_full_size(backend: str) -> None:
    """An orbit while moving: the next frame is frame 1 of a new view, a JPEG preview at half
    the width and height (a quarter of the pixels), and no other frame comes until rest; then a
    new view refines from frame 1 to n at full size as PNG, equal bit for bit to a fresh render
    of the moved camera; a message of an unknown type gets an error and changes nothing."""

    async def test(client: TestClient, view: View) -> None:
        ws = await client.ws_connect(f"/ws?token={TOKEN}")
        before = (await frames_until_done(ws))[-1][1]
        await ws.send_json({"type": "ack"})
        await ws.send_json({"type": "orbit", "dx": 40, "dy": 10, "moving": True})
        meta, moved = await next_frame(ws)
        assert (meta["version"], meta["frame"], meta["format"], meta["preview"]) == (
            1,
            1,
            "jpeg",
            True,
        )
        assert Image.open(io.BytesIO(moved)).format == "JPEG" and pixels(moved).shape == (24, 32, 3)
        await ws.send_json({"type": "ack"})
        with pytest.raises(asyncio.TimeoutError):  # moving, nothing new: nothing is drawn
            await ws.receive(timeout=QUIET)
        await ws.send_json({"type": "spin"})
        assert json.loads(await ws.receive_str(timeout=60))["type"] == "error"
        await ws.send_json({"type": "rest"})
        done = await frames_until_done(ws)
        counts = [m["frame"] for m, _ in done]
        assert counts == sorted(set(counts)) and counts[0] == 1 and counts[-1] == FRAMES
        assert {m["version"] for m, _ in done} == {2} and not any(m["preview"] for m, _ in done)
        assert done[-1][0]["format"] == "png" and done[-1][0]["size"] == [64, 48]
        assert view.data["scene"]["camera"]["eye"] != "auto"
        expected = encode(mfpipe.render(view.data, backend).image, "png")
        assert np.array_equal(pixels(done[-1][1]), pixels(expected))
        assert not np.array_equal(pixels(before), pixels(expected))
        await ws.close()

    served(backend, test)


@pytest.mark.slow
def test_view_command_warns_for_another_host(tmp_path: Path) -> None:
    """`mfpipe view --host H` says that others can reach it, prints the URL with its token on
    H, and a SIGINT stops it cleanly."""
    path = tmp_path / "pipeline.json"
    path.write_text(json.dumps(PIPELINE))
    command = [sys.executable, "-m", "mfpipe", "view", str(path), "--no-browser", "--port", "0"]
    process = subprocess.Popen(
        [*command, "--host", "localhost", "--backend", "warp"], stderr=subprocess.PIPE, text=True
    )
    try:
        assert process.stderr is not None
        lines = []
        for line in process.stderr:
            lines.append(line)
            if "token=" in line:
                break
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=60) == 0
    assert "warning" in lines[0] and "localhost" in lines[0]
    assert re.search(r"http://localhost:\d+/\?token=\S{20,}", lines[-1]), lines


def test_click_to_focus_sets_the_focal_distance(backend: str) -> None:
    """A focus message at the image's centre: the depth of field's focal distance becomes the
    view depth drawn there (between the clip planes), the view restarts and refines to a fresh
    render of that pipeline; a click where nothing is drawn changes nothing."""
    data = {**PIPELINE, "effects": [*PIPELINE["effects"], {"type": "depth_of_field"}]}
    view = View(mfpipe.load(data), backend, executor=Inline())

    async def main() -> None:
        async with TestClient(TestServer(make_app(view, TOKEN))) as client:
            ws = await client.ws_connect(f"/ws?token={TOKEN}")
            await frames_until_done(ws)
            await ws.send_json({"type": "ack"})
            assert view.renderers is not None
            camera = view.renderers.full.plan.camera
            await ws.send_json({"type": "focus", "u": 0.5, "v": 0.5})
            done = await frames_until_done(ws)
            dof = next(e for e in view.data["effects"] if e["type"] == "depth_of_field")
            assert done[-1][0]["version"] == 1
            assert camera.near < dof["focal_distance"] < camera.far
            assert dof["focal_distance"] != camera.target_distance
            expected = encode(mfpipe.render(view.data, backend).image, "png")
            assert np.array_equal(pixels(done[-1][1]), pixels(expected))
            await ws.send_json({"type": "ack"})
            await ws.send_json({"type": "focus", "u": 0.0, "v": 0.0})  # the white corner
            with pytest.raises(asyncio.TimeoutError):
                await ws.receive(timeout=QUIET)
            assert view.version == 1
            await ws.close()

    asyncio.run(main())


BAD_MESSAGES = [
    ('{"type":"orbit","dx":NaN,"dy":0}', "orbit.dx: Input should be a finite number"),
    ('{"type":"orbit","dx":Infinity,"dy":0}', "orbit.dx: Input should be a finite number"),
    ('{"type":"focus","u":1e400,"v":1}', "focus.u: Input should be a finite number"),
    ("[" * 100_000 + "]" * 100_000, "recursion limit"),
    ("[1,2]", "a message is a JSON object with a type"),
    ('{"type":"zoom","factor":1e300}', "zoom.factor"),
    ('{"type":"orbit","dx":"3","dy":0}', "orbit.dx: Input should be a valid number"),
    ('{"type":"pan","dx":1,"dy":0,"extra":1}', "pan.extra"),
    ("not json", "not a JSON message"),
]
"""Messages a page must not send, each with what its error says (the issue's five first)."""


def test_bad_messages_get_errors_and_change_nothing(backend: str) -> None:
    """Each bad message gets an error naming what is wrong, on a socket that stays open, and
    leaves the camera as it was; an orbit right after works (a new view refined to n, equal to
    a fresh render); zooming in or out as far as one can stops at the scene's limits."""

    async def test(client: TestClient, view: View) -> None:
        ws = await client.ws_connect(f"/ws?token={TOKEN}")
        await frames_until_done(ws)
        camera = dict(view.data["scene"]["camera"])
        for text, said in BAD_MESSAGES:
            await ws.send_str(text)
            reply = json.loads(await ws.receive_str(timeout=60))
            assert reply["type"] == "error" and said in reply["message"], (text[:40], reply)
        assert view.data["scene"]["camera"] == camera and view.version == 0
        await ws.send_json({"type": "ack"})
        await ws.send_json({"type": "orbit", "dx": 25, "dy": 5})
        done = await frames_until_done(ws)
        assert done[-1][0]["version"] == 1 and done[-1][0]["frame"] == FRAMES
        expected = encode(mfpipe.render(view.data, backend).image, "png")
        assert np.array_equal(pixels(done[-1][1]), pixels(expected))
        assert view.orbit is not None
        for factor, limit in ((20.0, 1), (0.05, 0)):
            for _ in range(12):
                await ws.send_json({"type": "zoom", "factor": factor, "moving": True})
            await ws.send_json({"type": "spin"})  # answered once the zooms before it are taken
            await message(ws, "error")
            assert view.orbit.distance == view.orbit.limits.distance[limit]
            assert np.isfinite(view.orbit.eye()).all()
        await ws.close()

    served(backend, test)


async def message(ws: ClientWebSocketResponse, kind: str) -> dict[str, Any]:
    """The next message of a type, acknowledging the frames that come before it."""
    while True:
        got = await ws.receive(timeout=60)
        if isinstance(got.data, bytes):
            await ws.send_json({"type": "ack"})
            continue
        data = json.loads(got.data)
        if data["type"] == kind:
            return data
