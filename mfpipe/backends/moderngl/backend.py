"""ModernGLBackend: the plan's passes as OpenGL 4.5 core programs on a headless EGL context."""

from __future__ import annotations

import os
from typing import ClassVar, get_args

import moderngl
import numpy as np

from mfpipe.backends.base import Backend, Readable
from mfpipe.backends.memory import check_memory, host_memory
from mfpipe.backends.moderngl import internals
from mfpipe.backends.moderngl.accumulate import AccumulatePass
from mfpipe.backends.moderngl.context import (
    Limits,
    Resources,
    create_context,
    is_software,
    renderer,
    shared_context,
    unavailable_reason,
)
from mfpipe.backends.moderngl.raster import GeometryPass, vertex_data
from mfpipe.backends.moderngl.shade import ShadePass
from mfpipe.backends.moderngl.shadow import ShadowPass
from mfpipe.backends.moderngl.ssao import SSAOPass
from mfpipe.contract import Frame, Plan, PreparedScene
from mfpipe.errors import BackendUnavailable

_DTYPES = {"f1": np.uint8, "f2": np.float16, "f4": np.float32}


def _image(texture: moderngl.Texture) -> np.ndarray:
    """A texture as float32 (H, W, C), top row first (window row 0 is the bottom)."""
    width, height = texture.size
    data = np.frombuffer(texture.read(), _DTYPES[texture.dtype])
    image = data.reshape(height, width, texture.components)[::-1].astype(np.float32)
    return image / np.float32(255.0) if texture.dtype == "f1" else image


_TARGET_BYTES = {"rgba32f": 16, "rgba16f": 8, "rgba8": 4}
"""Bytes per pixel of one accumulation target."""


def memory_need(scene: PreparedScene, plan: Plan) -> int:
    """Bytes of the textures and vertices open() allocates for plan: the G-buffer (position,
    depth), the frame, two accumulation targets (and two residuals for rgba32f), AO, the
    shadow map and the vertex buffer."""
    width, height = plan.size
    accumulation = 2 * _TARGET_BYTES[plan.accumulation_format]
    if plan.accumulation_format == "rgba32f":
        accumulation += 2 * 16
    per_pixel = 16 + 4 + 16 + accumulation + (4 if plan.has("ssao") else 0)
    shadow = 4 * plan.shadow_map_size**2 if plan.has("shadow") else 0
    return width * height * per_pixel + shadow + scene.triangle_count * 3 * 12


class ModernGLBackend(Backend):
    """Rasterizes with OpenGL through moderngl on the process's shared EGL context; open()
    makes the GL objects of a plan, close() releases them all."""

    name: ClassVar[str] = "moderngl"
    capabilities: ClassVar[frozenset[str]] = frozenset(
        {"rgba8", "rgba16f", "rgba32f", "stochastic"}
    )

    def __init__(self, device: str | None = None) -> None:
        super().__init__(device)
        self.debug = bool(os.environ.get("MFPIPE_GL_DEBUG"))
        """When True, render() checks the context for GL errors (a sync point on some drivers)."""
        self.resources: Resources | None = None
        self.geometry: GeometryPass | None = None
        self.shadow: ShadowPass | None = None
        self.ssao: SSAOPass | None = None
        self.shade: ShadePass | None = None
        self.accumulation: AccumulatePass | None = None
        self._frame = 0

    @classmethod
    def unavailable_reason(cls, device: str | None = None) -> str | None:
        """None if an EGL context of the needed OpenGL with float targets can be made (cached)."""
        return unavailable_reason(device)

    @classmethod
    def live_resources(cls) -> int:
        """moderngl contexts and GL objects alive in the process that are not released."""
        return internals.live_objects()

    @classmethod
    def runs_on(cls, device: str | None = None) -> str:
        """The OpenGL renderer and version of the EGL context (e.g. llvmpipe, software GL)."""
        return renderer() if unavailable_reason(device) is None else ""

    def open(self, scene: PreparedScene, plan: Plan) -> None:
        """Check the GL limits, upload the triangles once, compile and allocate only the passes."""
        reason = unavailable_reason(self.device)
        if reason is not None:
            raise BackendUnavailable(f"moderngl: {reason}")
        self.close()
        self.plan = plan
        # One EGL context per process (shared_context): each new one leaks inside moderngl.
        self.resources = res = Resources(shared_context(create_context))
        try:
            res.reset()
            self._build(res, scene, plan)
            res.check_error("open")
        except BaseException:
            self.close()
            raise

    def _build(self, res: Resources, scene: PreparedScene, plan: Plan) -> None:
        """Allocate the passes the plan names (limits and, on a software renderer, host memory
        checked before anything is allocated)."""
        limits = Limits.of(res.ctx)
        limits.check("output size", plan.size)
        if plan.has("shadow"):
            limits.check("shadow map size", (plan.shadow_map_size, plan.shadow_map_size))
        if is_software(res.ctx.info["GL_RENDERER"]):
            where = "the host (a software renderer draws in system memory)"
            check_memory("moderngl", where, memory_need(scene, plan), plan, host_memory())
        res.ctx.front_face = "ccw"
        res.ctx.cull_face = "back"
        vertices = res.buffer(vertex_data(scene))
        if plan.has("shadow"):
            self.shadow = ShadowPass(res, vertices, plan.shadow_map_size)
        self.geometry = GeometryPass(res, limits, scene, vertices, plan.size)
        if plan.has("ssao"):
            self.ssao = SSAOPass(res, self.geometry, plan.size, plan.samples.ssao.shape[1])
        self.shade = ShadePass(res, self.geometry, self.ssao, self.shadow, plan.size)
        self.accumulation = AccumulatePass(
            res, self.shade, plan.size, plan.accumulation_format, plan.rounding
        )

    def _ready(self) -> tuple[Resources, Plan]:
        """The open resources and plan, or an error if the backend is not open."""
        if self.resources is None or self.plan is None or self.accumulation is None:
            raise RuntimeError("moderngl backend is not open: call open(scene, plan) first")
        self.resources.activate()
        return self.resources, self.plan

    def render(self, frame: Frame, dirty: frozenset[str]) -> None:
        """Run the dirty passes of IF frame.index in dependency order."""
        res, plan = self._ready()
        assert self.geometry is not None and self.shade is not None
        self._frame = frame.index
        if self.shadow is not None and "shadow" in dirty:
            with self.timed("shadow"):
                self.shadow.run(frame)
        if "geometry" in dirty:
            with self.timed("geometry"):
                self.geometry.run(plan, frame)
        if self.ssao is not None and "ssao" in dirty:
            with self.timed("ssao"):
                self.ssao.run(plan, frame)
        if "shade" in dirty:
            with self.timed("shade"):
                self.shade.run(plan, frame)
        if self.debug:
            res.check_error(f"rendering frame {frame.index}")

    def accumulate(self, weight: float) -> None:
        """acc = acc + (IF - acc) * weight, rounded into the plan's format in the shader."""
        _, plan = self._ready()
        assert self.accumulation is not None
        with self.timed("accumulate"):
            self.accumulation.run(weight, self._frame, plan.rounding_seed)

    def read(self, what: Readable = "accumulated") -> np.ndarray:
        """Read a buffer back as float32, top row first."""
        self._ready()
        assert self.geometry is not None and self.shade is not None
        assert self.accumulation is not None
        if what == "accumulated":
            return _image(self.accumulation.result)
        if what == "frame":
            return _image(self.shade.frame)
        if what == "depth":
            return _image(self.geometry.depth)[..., 0]
        if what in ("normal", "albedo"):
            return self.geometry.per_face(_image(self.geometry.position), what)
        if what == "ao":
            if self.ssao is None:
                width, height = self.geometry.position.size
                return np.ones((height, width), np.float32)
            return _image(self.ssao.ao)[..., 0]
        if what == "shadow_map":
            if self.shadow is None:
                raise ValueError("no shadow map: the plan has no shadow pass")
            return _image(self.shadow.map)[..., 0]
        raise ValueError(f"cannot read {what!r}; readable: {', '.join(get_args(Readable))}")

    def sync(self) -> None:
        """Wait for the GL queue to drain (ctx.finish)."""
        if self.resources is not None:
            self.resources.activate()
            self.resources.ctx.finish()

    def close(self) -> None:
        """Release every GL object of this backend (the shared context stays); safe twice."""
        if self.resources is not None:
            self.resources.release()
        self.resources = None
        self.geometry = self.shadow = self.ssao = self.shade = self.accumulation = None
