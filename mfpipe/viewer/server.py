"""The viewer's HTTP side: the page (its style and script inlined), its icon, a WebSocket.

The page and the socket need the token (see guard); no file outside the viewer's own static
files is served. With a pipeline file to watch (the view's source), each save of it is loaded
and rendered (or its error shown). On shutdown every socket is closed first, so no open page
holds the server.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import functools
import hashlib
import weakref
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import Any

from aiohttp import WSCloseCode, WSMsgType, web

from mfpipe.viewer.guard import Guard, add_headers, middleware
from mfpipe.viewer.loop import Loop
from mfpipe.viewer.pages import Page
from mfpipe.viewer.view import View
from mfpipe.viewer.watch import saves

VIEW = web.AppKey("view", View)
SOCKETS = web.AppKey("sockets", weakref.WeakSet)
LOCAL = "127.0.0.1"
MAX_MESSAGE = 1 << 20
"""Largest message a page may send, bytes (a larger one closes its socket)."""
CLOSE_TIMEOUT = 0.5
"""Seconds a closing socket waits for the page's answer."""

STATIC = {
    "/favicon.svg": ("favicon.svg", "image/svg+xml"),
    "/favicon.ico": ("favicon.svg", "image/svg+xml"),
}
"""The page's files that need no token (they hold no secret): path -> (file, media type)."""

INLINED = ("app.css", "app.js")
"""The page's style and script, put into it where it names them (one request, not three)."""


@functools.cache
def static_file(name: str) -> bytes:
    """One of the page's files, shipped as package data (mfpipe/viewer/static/)."""
    return resources.files("mfpipe.viewer").joinpath("static", name).read_bytes()


@functools.cache
def page_html() -> tuple[bytes, tuple[str, ...]]:
    """The page with its style and script inlined, and their CSP hash sources (style first)."""
    html = static_file("index.html").decode()
    hashes = []
    for name in INLINED:
        text = static_file(name).decode()
        marker = f"/* {name} */"
        if html.count(marker) != 1:
            raise RuntimeError(f"index.html must name {name} once as {marker}")
        html = html.replace(marker, text)
        digest = base64.b64encode(hashlib.sha256(text.encode()).digest()).decode()
        hashes.append(f"'sha256-{digest}'")
    return html.encode(), tuple(hashes)


async def index(request: web.Request) -> web.Response:
    """The page."""
    body, _ = page_html()
    response = web.Response(body=body, content_type="text/html", charset="utf-8")
    response.headers["Cache-Control"] = "no-store"
    return response


async def static(request: web.Request) -> web.Response:
    """The page's icon."""
    name, kind = STATIC[request.path]
    return web.Response(body=static_file(name), content_type=kind)


async def socket(request: web.Request) -> web.WebSocketResponse:
    """One page's WebSocket: messages in (see protocol), frames and state out (see pages)."""
    view = request.app[VIEW]
    ws = web.WebSocketResponse(heartbeat=30, max_msg_size=MAX_MESSAGE, timeout=CLOSE_TIMEOUT)
    await ws.prepare(request)
    request.app[SOCKETS].add(ws)
    page = Page(ws)
    try:
        await view.connect(page)
        async for message in ws:
            if message.type == WSMsgType.TEXT:
                await view.receive(page, message.data)
            else:
                await page.tell({"type": "error", "message": "messages are JSON text"})
    finally:
        view.disconnect(page)
    return ws


async def close_sockets(app: web.Application) -> None:
    """on_shutdown: close every page's socket (going away), so the server can stop at once."""
    closing = [
        ws.close(code=WSCloseCode.GOING_AWAY, message=b"the viewer stopped")
        for ws in list(app[SOCKETS])
    ]
    await asyncio.gather(*closing, return_exceptions=True)


async def watch(view: View, path: Path) -> None:
    """Give each save of the pipeline file to the view (a good pipeline or its error)."""
    async for loaded in saves(path):
        view.take_file(loaded)


def make_app(
    view: View,
    token: str,
    bound: str = LOCAL,
    origins: Iterable[str] = (),
) -> web.Application:
    """The application: the page at /, the WebSocket at /ws, behind the guard of token (see
    guard.Guard for bound and origins); the view starts and stops with it, and so does
    the watch of its pipeline file (view.source, when given)."""
    style, script = page_html()[1]
    guard = Guard.of(token, bound, origins, style=style, script=script)
    app = web.Application(middlewares=[middleware(guard, frozenset(STATIC))])
    app[VIEW], app[SOCKETS] = view, weakref.WeakSet()
    app.router.add_get("/", index)
    app.router.add_get("/ws", socket)
    for path in STATIC:
        app.router.add_get(path, static)
    app.on_response_prepare.append(functools.partial(add_headers, guard))
    app.on_shutdown.append(close_sockets)
    app.cleanup_ctx.append(functools.partial(lifetime, view))
    return app


async def lifetime(view: View, app: web.Application) -> Any:
    """cleanup_ctx: start the view and its loop (and the file's watch); stop them after."""
    await view.start()
    tasks = [asyncio.create_task(Loop(view).run())]
    if view.source is not None:
        tasks.append(asyncio.create_task(watch(view, view.source)))
    yield
    for task in tasks:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
    await view.close()
