"""`mfpipe.show(pipeline)`: the viewer in a notebook cell, as a widget streamed over the kernel's
comm channel, so it works wherever the notebook's front end runs (a remote JupyterLab too).

Design: the widget (anywidget, the `notebook` extra) is one more page of a View: the same
renderers, orbit, preview frames while dragging and acknowledged frames as `mfpipe view`
(mfpipe.viewer.loop), with the kernel's comm in place of a WebSocket. Each frame becomes the
model's `frame` (PNG or JPEG bytes) and `meta` in one state update; the front end
(static/widget.js) draws it, acknowledges it and sends orbit, pan, zoom, focus and reset as the
page's messages (mfpipe.viewer.protocol), which the kernel hands to the view. No server and no
port: nothing but the kernel's own connection carries the frames.

The views run on the process's one asyncio loop in a background thread, so the kernel stays
free while frames refine; each show adds a view and stop() ends one. Renderers work on the
viewer's one render thread (mfpipe.viewer.frames.render_thread). Frontends without widgets
(nbconvert to PDF) get the image as it is when displayed (image/png). moderngl's one EGL
context stays current on the thread that made it: in a process that rendered with moderngl on
another thread first (mfpipe.render in the kernel, before show), show needs backend="warp" or a
new kernel.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
import time
from collections.abc import Coroutine
from pathlib import Path
from typing import Any, TypeVar

import anywidget
import numpy as np
import traitlets

from mfpipe.api import PipelineLike, Size
from mfpipe.loader import load
from mfpipe.scheduler import with_overrides
from mfpipe.viewer.frames import encode, render_thread
from mfpipe.viewer.loop import Loop
from mfpipe.viewer.pages import Page
from mfpipe.viewer.view import View

T = TypeVar("T")

FIRST_FRAME_S = 120.0
"""Longest wait for frame 1 after the renderer opened (a stuck backend: an error, not a hang)."""

_LOOP: list[asyncio.AbstractEventLoop] = []
"""The process's one loop of the shown views, made on the first show and kept."""
_LOOP_LOCK = threading.Lock()


def views_loop() -> asyncio.AbstractEventLoop:
    """The loop every show() runs its view on, in a daemon thread of its own."""
    with _LOOP_LOCK:
        if not _LOOP:
            loop = asyncio.new_event_loop()
            threading.Thread(target=loop.run_forever, name="mfpipe-show", daemon=True).start()
            _LOOP.append(loop)
        return _LOOP[0]


def on_loop(coroutine: Coroutine[Any, Any, T]) -> T:
    """Run coroutine on the views' loop and wait for its result here; interrupted (the
    kernel's stop button), it is cancelled there too, so no half-started view stays."""
    future = asyncio.run_coroutine_threadsafe(coroutine, views_loop())
    try:
        return future.result()
    except BaseException:
        future.cancel()
        raise


class CommSocket:
    """A widget as the socket of a Page (see pages.Socket): a frame's announcement and its
    bytes become the model's meta and frame in one state update; every other message (the
    view's state, errors, the legend) is a custom comm message, its bytes as a buffer."""

    def __init__(self, widget: Shown) -> None:
        self.widget = widget
        self.announced: dict[str, Any] | None = None
        """A message whose bytes come next (Page.tell sends the two under one lock)."""

    async def send_str(self, data: str) -> None:
        """A message: kept until its bytes come, or sent at once."""
        message = json.loads(data)
        if "bytes" in message:
            self.announced = message
        else:
            self.widget.send(message)

    async def send_bytes(self, data: bytes) -> None:
        """The bytes of the message announced last."""
        message, self.announced = self.announced, None
        if message is None:
            raise RuntimeError("bytes sent to a widget without a message announcing them")
        if message["type"] == "frame":
            with self.widget.hold_sync():
                self.widget.meta = message
                self.widget.frame = data
        else:
            self.widget.send(message, [data])


class Shown(anywidget.AnyWidget):
    """One shown view: a notebook displays it as the live widget (or its current image where
    widgets are not shown); image() reads the multi-frame, stop() ends it."""

    _esm = Path(__file__).with_name("static") / "widget.js"
    frame = traitlets.Bytes(b"").tag(sync=True)
    """The newest frame sent: sRGB PNG (the complete multi-frame) or JPEG bytes."""
    meta = traitlets.Dict().tag(sync=True)
    """What goes with it: frame, frames, format, backend, size, preview (see loop.Loop.meta)."""
    width = traitlets.Int(0).tag(sync=True)
    height = traitlets.Int(0).tag(sync=True)
    """The size the frames are drawn at (previews while dragging are smaller, scaled up)."""

    def __init__(self, view: View) -> None:
        super().__init__()
        self.view = view
        self.page = Page(CommSocket(self))
        self.task: asyncio.Task | None = None
        self.on_msg(self._received)

    async def start(self) -> None:
        """On the views' loop: open the renderer, connect the widget as a page and start the
        loop; return once frame 1 reached the model (the loop's error, or a timeout, raises)."""
        view = self.view
        try:
            await view.start()
            assert view.renderers is not None
            self.width, self.height = view.renderers.full.plan.size
            await view.connect(self.page)
            self.task = asyncio.create_task(Loop(view).run())
            deadline = time.monotonic() + FIRST_FRAME_S
            while not self.frame:
                if self.task.done():
                    self.task.result()
                if time.monotonic() > deadline:
                    raise TimeoutError(f"mfpipe.show: no frame in {FIRST_FRAME_S:.0f} s")
                await asyncio.sleep(0.01)
        except BaseException:
            await self._end()
            raise

    def _received(self, _widget: Any, content: Any, _buffers: Any) -> None:
        """A message of the front end (in the kernel's thread): given to the view on its loop,
        which parses it strictly and tells the widget of any error."""
        if self.task is not None and not self.task.done():
            text = json.dumps(content)
            asyncio.run_coroutine_threadsafe(self.view.receive(self.page, text), views_loop())

    async def _end(self) -> None:
        """On the views' loop: stop the view's loop and close its renderers."""
        task, self.task = self.task, None
        if task is not None:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        self.view.disconnect(self.page)
        await self.view.close()

    @property
    def size(self) -> tuple[int, int]:
        """The image's (width, height) in pixels."""
        return self.width, self.height

    def image(self) -> np.ndarray:
        """The multi-frame accumulated so far, (H, W, 4) float32 linear RGBA, top row first
        (read in the render thread, between two frames)."""
        renderers = self.view.renderers
        if renderers is None:
            raise RuntimeError("mfpipe.show: this view was stopped; show the pipeline again")
        return render_thread().submit(renderers.full.image).result()

    def _repr_mimebundle_(self, **kwargs: Any) -> tuple[dict, dict] | None:
        """The widget, and the current multi-frame as sRGB PNG for frontends without widgets."""
        bundle = super()._repr_mimebundle_(**kwargs)
        if bundle is None or self.view.renderers is None:
            return bundle
        data, metadata = bundle
        return {**data, "image/png": encode(self.image(), "png")}, metadata

    def stop(self) -> None:
        """Stop refining and close the renderer and the widget (twice is fine)."""
        if self.view.renderers is not None:
            on_loop(self._end())
        self.close()


def show(
    pipeline: PipelineLike,
    backend: str | list[str] | None = None,
    size: Size | None = None,
) -> Shown:
    """Show the interactive view of pipeline in a notebook: returns once frame 1 is drawn, a
    widget that refines to frame n and follows orbit (drag), pan (shift-drag), zoom (wheel),
    focus (click) and reset (double-click); stop() ends it.

    >>> view = mfpipe.show("examples/voronoi.yaml", backend="warp")  # doctest: +SKIP
    >>> view.image().shape  # doctest: +SKIP
    (360, 640, 4)
    """
    shown = Shown(View(with_overrides(load(pipeline), size=size), backend))
    on_loop(shown.start())
    return shown
