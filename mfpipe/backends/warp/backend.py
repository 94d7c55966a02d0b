"""WarpBackend: the plan's passes as warp kernels, a software rasterizer on warp's devices."""

from __future__ import annotations

import gc
import sys
import time
from typing import ClassVar, get_args

import numpy as np

from mfpipe.backends.base import Backend, Readable
from mfpipe.backends.memory import check_memory
from mfpipe.backends.warp import accumulate, raster, shade, ssao, triangles
from mfpipe.backends.warp.accumulate import AccumulatePass
from mfpipe.backends.warp.context import (
    STARTUP,
    Launcher,
    Limits,
    available_memory,
    device_description,
    load_modules,
    resolve_device,
    unavailable_reason,
    warp,
)
from mfpipe.backends.warp.raster import GeometryPass, SceneArrays
from mfpipe.backends.warp.shade import ShadePass
from mfpipe.backends.warp.shadow import ShadowPass
from mfpipe.backends.warp.ssao import SSAOPass
from mfpipe.contract import Frame, Plan, PreparedScene
from mfpipe.errors import BackendUnavailable

_ACC_BYTES = {"rgba32f": 32, "rgba16f": 8, "rgba8": 4}
"""Accumulation bytes per pixel (rgba32f: the sum and its rounding residual)."""
_TRIANGLE_BYTES = 56 + 48
"""A ScreenTriangle and its Planes (warp structs), per triangle and raster."""


def memory_need(scene: PreparedScene, plan: Plan) -> int:
    """Bytes of the arrays open() allocates for plan (an estimate, a little low, not high):
    the G-buffer and its raster keys, the frame, the accumulation, AO, the shadow map and the
    triangles (uploaded, and the screen triangles of each raster)."""
    width, height = plan.size
    per_pixel = 8 + 12 + 12 + 16 + 16 + _ACC_BYTES.get(plan.accumulation_format, 16)
    if plan.has("ssao"):
        per_pixel += 4
    need = width * height * per_pixel
    rasters = 1
    if plan.has("shadow"):
        need += plan.shadow_map_size**2 * 4
        rasters = 2
    faces = scene.triangle_count
    return need + faces * (36 + 12 + 12) + int(faces * raster.ROOM) * _TRIANGLE_BYTES * rasters


class WarpBackend(Backend):
    """Rasterizes with warp kernels on 'cpu' (default) or a CUDA device ('cuda', 'cuda:N').

    ``setup_times`` holds the seconds of the last open(): 'init' (the process's one warp
    start-up), 'compile:<module>' (building the module's kernels, or loading them from warp's
    disk cache) and 'upload' (geometry, buffers).
    """

    name: ClassVar[str] = "warp"
    capabilities: ClassVar[frozenset[str]] = frozenset(
        {"rgba8", "rgba16f", "rgba32f", "stochastic"}
    )

    def __init__(self, device: str | None = None) -> None:
        super().__init__(device)
        self.launcher: Launcher | None = None
        self.scene: SceneArrays | None = None
        self.geometry: GeometryPass | None = None
        self.shadow: ShadowPass | None = None
        self.ssao: SSAOPass | None = None
        self.shade: ShadePass | None = None
        self.accumulation: AccumulatePass | None = None
        self._frame = 0

    @classmethod
    def unavailable_reason(cls, device: str | None = None) -> str | None:
        """None if warp starts here and the device exists; else why not."""
        return unavailable_reason(device)

    @classmethod
    def live_resources(cls) -> int:
        """warp arrays holding memory in the process (type annotations, which hold none, are
        not counted); 0 when warp was never imported."""
        wp = sys.modules.get("warp")
        if wp is None:
            return 0
        return sum(isinstance(o, wp.array) and getattr(o, "ptr", None) is not None
                   for o in gc.get_objects())

    @classmethod
    def runs_on(cls, device: str | None = None) -> str:
        """warp's version and the device (cpu, or the CUDA device's name)."""
        return device_description(device) if unavailable_reason(device) is None else ""

    def open(self, scene: PreparedScene, plan: Plan) -> None:
        """Compile the kernels of the plan's passes, upload the triangles, allocate the passes."""
        reason = unavailable_reason(self.device)
        if reason is not None:
            raise BackendUnavailable(f"warp: {reason}")
        self.close()
        limits = Limits()
        limits.check("output size", plan.size)
        if plan.has("shadow"):
            limits.check("shadow map size", (plan.shadow_map_size, plan.shadow_map_size))
        warp()
        device = resolve_device(self.device)
        need = memory_need(scene, plan)
        check_memory("warp", f"device '{device}'", need, plan, available_memory(device))
        self.setup_times = dict(STARTUP)
        self.plan = plan
        try:
            modules = [triangles, raster, shade, accumulate] + ([ssao] if plan.has("ssao") else [])
            for module, seconds in load_modules(modules, device).items():
                self.setup_times[f"compile:{module}"] = seconds
            started = time.perf_counter()
            self._build(scene, plan, device)
            self.sync()
            self.setup_times["upload"] = time.perf_counter() - started
        except RuntimeError as exc:
            self.close()
            if "failed to allocate" not in str(exc).lower():
                raise
            width, height = plan.size
            raise BackendUnavailable(
                f"warp: not enough memory on device '{device}' for the buffers of a "
                f"{width}x{height} output ({exc}); choose a smaller size or shadow map"
            ) from exc
        except BaseException:
            self.close()
            raise

    def _build(self, scene: PreparedScene, plan: Plan, device: str) -> None:
        """Allocate the passes the plan names, and nothing else."""
        self.launcher = launcher = Launcher(device)
        self.scene = SceneArrays(scene, device)
        if plan.has("shadow"):
            self.shadow = ShadowPass(launcher, self.scene, plan.shadow_map_size)
        self.geometry = GeometryPass(launcher, self.scene, plan.size)
        if plan.has("ssao"):
            self.ssao = SSAOPass(launcher, self.geometry, plan.size, plan.samples.ssao.shape[1])
        self.shade = ShadePass(launcher, self.geometry, self.ssao, self.shadow, plan.size)
        self.accumulation = AccumulatePass(launcher, self.shade, plan.size,
                                           plan.accumulation_format, plan.rounding)

    def _ready(self) -> Plan:
        """The plan, or an error if the backend is not open."""
        if self.launcher is None or self.plan is None:
            raise RuntimeError("warp backend is not open: call open(scene, plan) first")
        return self.plan

    def render(self, frame: Frame, dirty: frozenset[str]) -> None:
        """Run the dirty passes of IF frame.index in dependency order."""
        plan = self._ready()
        self._frame = frame.index
        if self.shadow is not None and "shadow" in dirty:
            with self.timed("shadow"):
                self.shadow.run(frame)
        if self.geometry is not None and "geometry" in dirty:
            with self.timed("geometry"):
                self.geometry.run(plan, frame)
        if self.ssao is not None and "ssao" in dirty:
            with self.timed("ssao"):
                self.ssao.run(plan, frame)
        if self.shade is not None and "shade" in dirty:
            with self.timed("shade"):
                self.shade.run(plan, frame)

    def accumulate(self, weight: float) -> None:
        """acc = acc + (IF - acc) * weight, rounded into the plan's format."""
        plan = self._ready()
        assert self.accumulation is not None
        with self.timed("accumulate"):
            self.accumulation.run(weight, self._frame, plan.rounding_seed)

    def read(self, what: Readable = "accumulated") -> np.ndarray:
        """Read a buffer back as float32, top row first."""
        self._ready()
        assert self.geometry is not None and self.shade is not None
        assert self.accumulation is not None
        g = self.geometry
        if what == "accumulated":
            return _top_first(self.accumulation.read())
        if what == "frame":
            return _top_first(g.image(self.shade.frame, 4))
        if what == "depth":
            return _top_first(g.raster.depth())
        if what == "normal":
            return _top_first(g.image(g.normal, 3))
        if what == "albedo":
            return _top_first(g.image(g.albedo, 3))
        if what == "ao":
            if self.ssao is None:
                return np.ones(g.size[::-1], np.float32)
            return _top_first(g.image(self.ssao.ao, 1))
        if what == "shadow_map":
            if self.shadow is None:
                raise ValueError("no shadow map: the plan has no shadow pass")
            return self.shadow.read()
        raise ValueError(f"cannot read {what!r}; readable: {', '.join(get_args(Readable))}")

    def sync(self) -> None:
        """Wait until the device has finished all launched work."""
        if self.launcher is not None:
            warp().synchronize_device(self.launcher.device)

    def close(self) -> None:
        """Free every array and stop the launch threads; safe to call twice."""
        if self.launcher is not None:
            self.launcher.close()
        self.launcher = None
        self.scene = self.geometry = self.shadow = self.ssao = self.shade = None
        self.accumulation = None


def _top_first(image: np.ndarray) -> np.ndarray:
    """A window-ordered (row 0 at the bottom) array as float32, top row first."""
    return np.ascontiguousarray(image[::-1], dtype=np.float32)


__all__ = ["WarpBackend"]
