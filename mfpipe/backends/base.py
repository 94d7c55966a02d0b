"""The backend contract: what the scheduler calls, what a backend must return."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections import defaultdict
from collections.abc import Iterator
from contextlib import contextmanager
from typing import ClassVar, Literal

import numpy as np

from mfpipe.contract import Frame, Plan, PreparedScene

Readable = Literal["accumulated", "frame", "depth", "normal", "albedo", "ao", "shadow_map"]
"""Buffers read() returns; "depth" and "shadow_map" are reversed-Z window depth (1 at the near
plane, 0 at the far plane and where nothing was drawn, see mfpipe.conventions)."""


class Backend(ABC):
    """A renderer that runs the passes a Plan asks for; it never decides what to render.

    Lifecycle: ``open(scene, plan)`` once, then per frame ``render(frame, dirty)`` and
    ``accumulate(weight)``, ``read(...)`` when a caller asks, ``close()`` at the end (also by
    leaving a ``with`` block). Images come back float32, top row first.
    """

    name: ClassVar[str]
    """The registry's name of the backend (its entry point in the group mfpipe.backends)."""
    capabilities: ClassVar[frozenset[str]] = frozenset()
    """Feature flags tests and callers select on (never on the name)."""

    def __init__(self, device: str | None = None) -> None:
        self.device = device
        """The device asked for (None: the backend's default), e.g. 'cuda:0' for warp."""
        self.plan: Plan | None = None
        """The plan of the last open() or update(); None before open()."""
        self.profile = False
        """When True, every pass is synchronised and timed into pass_times (slower); the
        scheduler sets it before open()."""
        self.pass_times: dict[str, list[float]] = defaultdict(list)
        """Seconds of each run of each pass, by pass name (only while profile is True)."""
        self.setup_times: dict[str, float] = {}
        """Seconds of the parts of the last open(), by name (e.g. warp's 'compile:<module>');
        the scheduler reports them as 'open:<name>'. {} when the backend times nothing."""

    @contextmanager
    def timed(self, name: str) -> Iterator[None]:
        """Time a pass into pass_times when profiling; otherwise just run it."""
        if not self.profile:
            yield
            return
        self.sync()
        start = time.perf_counter()
        yield
        self.sync()
        self.pass_times[name].append(time.perf_counter() - start)

    def update(self, plan: Plan) -> None:
        """Take a new plan with the same passes, size and format (new camera, light, samples).

        Backends read every per-frame uniform from ``self.plan`` when they render, so this is
        all a camera or parameter change needs; a structural change re-opens the backend.
        """
        self.plan = plan

    @classmethod
    @abstractmethod
    def unavailable_reason(cls, device: str | None = None) -> str | None:
        """None if this backend can start here on device, else why not and what to install."""

    @classmethod
    def runs_on(cls, device: str | None = None) -> str:
        """What this backend renders with here (driver, device), for `mfpipe backends`; '' when
        it cannot start."""
        return ""

    @classmethod
    @abstractmethod
    def live_resources(cls) -> int:
        """How many device objects of this backend are alive in the whole process (GL objects
        not released, device arrays holding memory): 0 when every instance is closed. Leak
        checks call this; it must not start the backend."""

    @abstractmethod
    def open(self, scene: PreparedScene, plan: Plan) -> None:
        """Upload the geometry and create only the resources the plan's passes need."""

    @abstractmethod
    def render(self, frame: Frame, dirty: frozenset[str]) -> None:
        """Render intermediate frame `frame.index`, running only the passes named in dirty."""

    @abstractmethod
    def accumulate(self, weight: float) -> None:
        """acc = acc + (IF - acc) * weight, stored in the plan's accumulation format."""

    @abstractmethod
    def read(self, what: Readable = "accumulated") -> np.ndarray:
        """A buffer as float32, top row first: (H, W, 4) images, (H, W) depth and AO."""

    @abstractmethod
    def sync(self) -> None:
        """Wait until all submitted work is done (for honest timings)."""

    @abstractmethod
    def close(self) -> None:
        """Release every resource; safe to call twice."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
