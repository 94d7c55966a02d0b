"""One pipeline being looked at: its renderers in the render thread, the orbit camera and the
effect controls the pages move, the live pipeline file, and what the pages are told.

The page's messages are parsed first (mfpipe.viewer.protocol) and only a valid one changes
the view; the loop that draws and streams is mfpipe.viewer.loop.
"""

from __future__ import annotations

import asyncio
import copy
import logging
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mfpipe.errors import MfpipeError
from mfpipe.viewer import controls, protocol
from mfpipe.viewer.frames import render_thread
from mfpipe.viewer.legend_image import Legend
from mfpipe.viewer.orbit import Orbit
from mfpipe.viewer.pages import Page, Pages
from mfpipe.viewer.redact import for_page
from mfpipe.viewer.renderers import Renderers, fit, sized, startable
from mfpipe.viewer.watch import merged
from mfpipe_schemas import Pipeline
from mfpipe_schemas.pipeline import MAX_TARGET

log = logging.getLogger("mfpipe.viewer")


@dataclass
class View:
    """The renderers and the pages looking at them; the state every interaction changes.

    Interactions (orbit, pan, zoom, focus, effect controls, viewport, reset, backend) and saves
    of the pipeline file change the pipeline data; the loop turns a change into a frame: a
    small one while the page drags, else one Renderer.update and accumulation to n.
    """

    pipeline: Pipeline
    backend: str | list[str] | None = None
    size: tuple[int, int] | None = None
    """The largest size drawn (both sides); without a page's viewport, the size drawn."""
    frames: int | None = None
    executor: Executor | None = None
    """Where the renderers work; None: the process's one render thread (render_thread())."""
    source: Path | None = None
    """The pipeline file, watched while served (see server.make_app); names in messages are
    relative to its folder."""
    pages: Pages = field(default_factory=Pages)

    def __post_init__(self) -> None:
        self.executor = self.executor or render_thread()
        self.data = self.pipeline.model_dump()
        self.good = copy.deepcopy(self.data)
        """The pipeline data the renderer draws now (set in the render thread, with its update)."""
        self.file_data = copy.deepcopy(self.data)
        """The pipeline as the file last validated it (what its next save is compared with)."""
        self.file_error: str | None = None
        """Why the file's last save did not load (as the page may read it), until a good one."""
        self.new_file: dict[str, Any] | None = None
        """A good save of the file, until the loop has rendered it."""
        width, height = self.pipeline.output.size
        self.render_size: tuple[int, int] = self.size or (width, height)
        self.viewport: tuple[int, int] | None = None
        """The page's image area (CSS pixels), once a page told it."""
        self.renderers: Renderers | None = None
        self.orbit: Orbit | None = None
        self.changed = self.moving = self.stale = self.reorbit = False
        """changed: data differs from what was drawn; moving: a drag is on; stale: the
        full-size renderer has not drawn the data the preview did; reorbit: take the orbit
        from the renderer after its next update (a reset to the file's camera)."""
        self.focus: tuple[float, float] | None = None
        """A point (u, v) clicked to focus on, until the loop takes it."""
        self.switch_to: str | None = None
        """A backend the page picked, until the loop switches."""
        self.auto: dict[str, Any] = {}
        """The values `auto` settings resolved to in the plans drawn so far (a slider moved off
        auto keeps the file's auto value for its range)."""
        self.controls_sent: dict[str, Any] | None = None
        self.backends: list[dict[str, str]] = []
        """The backends that can start here: name and what each runs on."""
        self.legend = Legend("none", None)
        self.legend_key: tuple = ("none",)
        self.wake = asyncio.Event()
        self.version = 0
        """Counts the views: each change of the pipeline starts a new one."""
        self.saves = 0
        self.runs_on = ""

    async def call(self, func: Any, *args: Any) -> Any:
        """Run func in the render thread (all renderer work goes there)."""
        return await asyncio.get_running_loop().run_in_executor(self.executor, func, *args)

    @property
    def cap(self) -> tuple[int, int]:
        """The largest render size a page's viewport may ask for."""
        return self.size or (MAX_TARGET, MAX_TARGET)

    async def start(self) -> None:
        """Open the renderer (in the render thread) and read the camera it resolved."""
        drawn = sized(self.data, self.render_size)
        self.renderers = await self.call(Renderers, drawn, self.backend, self.frames)
        statuses = await self.call(startable)
        self.backends = [{"name": s.name, "runs_on": s.runs_on} for s in statuses]
        self.orbit_from_renderer()
        self.runs_on = type(self.renderers.full.backend).runs_on()
        self.controls_sent = self.controls_message()

    def orbit_from_renderer(self) -> None:
        """The orbit of the camera the renderer resolved (auto framing included)."""
        assert self.renderers is not None
        renderer = self.renderers.full
        setup, scene = renderer.plan.camera, renderer.scene
        bounds = scene.bounds + scene.origin
        self.orbit = Orbit.looking(setup.eye + scene.origin, setup.target + scene.origin, bounds)

    async def receive(self, page: Page, text: str) -> None:
        """Act on one message of a page; whatever goes wrong is told to that page as an error
        (and logged), never raised: the page's socket stays open."""
        try:
            await self.handle(page, protocol.parse(text))
        except (MfpipeError, ValueError, OSError) as exc:
            await page.tell({"type": "error", "message": for_page(str(exc), self.source)})
        except Exception as exc:  # a bug: logged in one line, the page told, the socket kept
            log.warning("a page's message failed: %s: %s", type(exc).__name__, exc)
            await page.tell({"type": "error", "message": f"the viewer failed: {exc}"})

    async def handle(self, page: Page, message: protocol.AnyMessage) -> None:
        """Act on a parsed message (raises ValueError or MfpipeError, changing nothing)."""
        if isinstance(message, protocol.Ack):
            self.acknowledge(page)
        elif isinstance(message, protocol.Save):
            for download in await self.save(message.format):
                await page.tell(download.message(), download.data)
        else:
            self.interact(message)

    def interact(self, message: protocol.AnyMessage) -> None:
        """Apply a message that changes the view (see protocol); a bad one raises ValueError
        (or a PipelineError naming the field) and changes nothing."""
        assert self.orbit is not None
        if isinstance(message, protocol.Orbit | protocol.Zoom):
            self.move(message)
        elif isinstance(message, protocol.Rest):
            self.moving = False
            self.changed |= self.stale
        elif isinstance(message, protocol.Focus):
            self.focus = (message.u, message.v)
        elif isinstance(message, protocol.Effect):
            self.data = controls.edited(self.data, message.model_dump(exclude_none=True))
            self.changed = True
        elif isinstance(message, protocol.Viewport):
            self.viewport = (message.width, message.height)
            size = fit(self.viewport, self.cap)
            self.changed |= size != self.render_size
            self.render_size = size
        elif isinstance(message, protocol.Reset):
            self.data["scene"]["camera"] = copy.deepcopy(self.file_data["scene"]["camera"])
            self.changed = self.reorbit = True
            self.moving = False
        elif isinstance(message, protocol.SwitchBackend):
            names = [b["name"] for b in self.backends]
            if message.name not in names:
                raise ValueError(f"backend {message.name!r} cannot start here: {', '.join(names)}")
            self.switch_to = message.name
        self.wake.set()

    def move(self, message: protocol.Orbit | protocol.Zoom) -> None:
        """Orbit, pan or zoom: the new camera is computed whole, and stored only if valid."""
        assert self.orbit is not None
        if isinstance(message, protocol.Zoom):
            orbit = self.orbit.zoomed(message.factor)
        else:
            turn = self.orbit.orbited if message.type == "orbit" else self.orbit.panned
            orbit = turn(message.dx, message.dy)
        camera = orbit.camera()
        self.orbit = orbit
        self.data["scene"]["camera"].update(camera)
        self.moving, self.changed = message.moving, True

    def take_file(self, loaded: dict[str, Any] | MfpipeError) -> None:
        """A save of the pipeline file: an error is told to every page (the image stays); a
        good pipeline is merged with what the page changed (see watch.merged) and rendered,
        unless it holds the same values as the file before (a comment or layout edit)."""
        if isinstance(loaded, MfpipeError) or loaded == self.file_data:
            self.file_error = self.page_error(loaded) if isinstance(loaded, MfpipeError) else None
            self.pages.broadcast(self.file_message())  # a save that changes no value: no frame
            return
        self.new_file = loaded
        self.data = merged(self.file_data, loaded, self.data)
        self.changed = True
        self.wake.set()

    def page_error(self, exc: BaseException) -> str:
        """An error as the pages read it (see redact.for_page); the whole text is logged."""
        shown = for_page(str(exc), self.source)
        if shown != str(exc):
            log.warning("%s", exc)
        return shown

    def file_message(self) -> dict[str, Any]:
        """The file's state for a page: its last error, or that it loads."""
        if self.file_error is None:
            return {"type": "file_ok"}
        return {"type": "file_error", "message": self.file_error}

    def controls_message(self) -> dict[str, Any]:
        """The effect controls for a page (see controls.describe)."""
        assert self.renderers is not None
        self.auto.update(self.renderers.full.plan.scene.get("auto", {}))
        described = controls.describe(self.data, self.file_data, self.auto)
        return {"type": "controls", "controls": described}

    def backends_message(self) -> dict[str, Any]:
        """The backend drawn with and those the page may pick."""
        assert self.renderers is not None
        current = self.renderers.full.backend.name
        return {
            "type": "backends",
            "current": current,
            "runs_on": self.runs_on,
            "choices": self.backends,
        }

    async def connect(self, page: Page) -> None:
        """A page connected: tell it the view's state, then stream frames to it."""
        for message in (self.controls_message(), self.file_message(), self.backends_message()):
            await page.tell(message)
        await page.tell(self.legend.message(), self.legend.png)
        self.pages.append(page)
        self.wake.set()

    def disconnect(self, page: Page) -> None:
        """A page went away."""
        if page in self.pages:
            self.pages.remove(page)

    def acknowledge(self, page: Page) -> None:
        """The page has shown its frame: it may be sent the next."""
        page.credit = 1
        self.wake.set()

    async def save(self, fmt: str) -> list[Any]:
        """The multi-frame as it is now (PNG or EXR) and its pipeline YAML with the camera
        filled in (see save.downloads), numbered view-001, view-002, ..."""
        from mfpipe.viewer.save import downloads

        renderers = self.renderers
        assert renderers is not None and self.orbit is not None
        image, frame, frames, drawn = await self.call(
            lambda: (renderers.full.image(), renderers.full.frame, renderers.full.frames, self.good)
        )
        data = copy.deepcopy(drawn)  # the file's size and frames, not --size and --frames
        if data["scene"]["camera"]["eye"] == "auto":
            data["scene"]["camera"].update(self.orbit.camera())
        self.saves += 1
        return await asyncio.to_thread(downloads, self.saves, fmt, image, data, frame, frames)

    async def close(self) -> None:
        """Close the renderers in the render thread."""
        if self.renderers is not None:
            renderers, self.renderers = self.renderers, None
            await self.call(renderers.close)
