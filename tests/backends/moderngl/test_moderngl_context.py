"""The moderngl backend's context: availability probe, resource release, GL size limits."""

from __future__ import annotations

import ctypes
import dataclasses

import numpy as np
import pytest

from mfpipe import BackendUnavailable, plugins
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from mfpipe_schemas import Pipeline
from tests.helpers import boxes_pipeline

moderngl_backend = pytest.importorskip("mfpipe_moderngl")
context = pytest.importorskip("mfpipe_moderngl.context")

REASON = context.unavailable_reason()
needs_egl = pytest.mark.skipif(REASON is not None, reason=f"moderngl unavailable: {REASON}")

# SSAO's radius: a few pixels at 16 x 12 (the auto one is under a pixel there, a plan warning)
ALL_EFFECTS = [{"type": "antialiasing"}, {"type": "depth_of_field"},
               {"type": "ssao", "samples_per_frame": 5, "radius": 0.5},
               {"type": "soft_shadows", "map_size": 64}]


def _scene_and_plan(effects: list) -> tuple:
    """A prepared one-box scene and its plan (16 x 12 pixels, 3 frames if anything varies)."""
    pipeline = Pipeline.model_validate(boxes_pipeline(
        [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}],
        effects=effects, frames=3 if effects else 1, output={"size": [16, 12]}))
    scene = prepare_scene(pipeline.scene)
    return scene, make_plan(pipeline, scene)


def test_unavailable_reason_is_cached_and_rejects_devices() -> None:
    """The probe runs once per process; a device other than None is refused with a reason."""
    first = context.unavailable_reason()
    hits = context._probe.cache_info().hits
    assert context.unavailable_reason() == first
    assert context._probe.cache_info().hits == hits + 1
    assert first is None or "apt-get install libegl1 libgl1-mesa-dri libgbm1" in first
    reason = moderngl_backend.ModernGLBackend.unavailable_reason("cuda:0")
    assert reason is not None and "'cuda:0'" in reason and "default EGL display" in reason
    (status,) = plugins.status(["moderngl:cuda:0"])
    assert not status.available


@needs_egl
@pytest.mark.parametrize("effects", [[], ALL_EFFECTS], ids=["no-effects", "all-effects"])
def test_close_releases_every_gl_object(effects: list) -> None:
    """After render and close every tracked object and the context are released, idempotently.

    Resources is the only factory the backend uses, so its count is the backend's GL objects;
    debug mode also checks the GL error flag after every frame.
    """
    scene, plan = _scene_and_plan(effects)
    backend = moderngl_backend.ModernGLBackend()
    backend.debug = True
    backend.open(scene, plan)
    resources = backend.resources
    assert resources.live() == len(resources.objects) > 0
    for i in range(plan.frames):
        backend.render(plan.samples.frame(i), plan.dirty(i))
        backend.accumulate(1.0 / (i + 1))
    assert backend.read().shape == (12, 16, 4)
    backend.close()
    assert resources.live() == 0
    assert type(resources.ctx.mglo).__name__ == "InvalidObject"
    backend.close()
    assert backend.resources is None


@needs_egl
def test_only_the_planned_passes_get_resources() -> None:
    """Without effects there is no shadow map, no AO target and no SSAO program."""
    scene, plan = _scene_and_plan([])
    with moderngl_backend.ModernGLBackend() as backend:
        backend.open(scene, plan)
        assert backend.passes.get("shadow") is None and backend.passes.get("ssao") is None
        assert np.array_equal(backend.read("ao"), np.ones((12, 16), np.float32))
        with pytest.raises(ValueError, match="no shadow pass"):
            backend.read("shadow_map")
        programs = [o for o in backend.resources.objects if type(o).__name__ == "Program"]
        assert len(programs) == 3  # geometry, shade, accumulate


@needs_egl
def test_depth_targets_are_float32() -> None:
    """The G-buffer and shadow depth textures are GL_DEPTH_COMPONENT32F (not moderngl's 24)."""
    scene, plan = _scene_and_plan(ALL_EFFECTS)
    gl = ctypes.CDLL("libGL.so.1")
    value = ctypes.c_int()
    with moderngl_backend.ModernGLBackend() as backend:
        backend.open(scene, plan)
        for texture in (backend.passes["geometry"].depth, backend.passes["shadow"].map):
            gl.glBindTexture(0x0DE1, texture.glo)
            gl.glGetTexLevelParameteriv(0x0DE1, 0, 0x1003, ctypes.byref(value))
            assert value.value == 0x8CAC  # GL_TEXTURE_INTERNAL_FORMAT == GL_DEPTH_COMPONENT32F


@needs_egl
@pytest.mark.parametrize("target", ["output", "shadow map"])
def test_size_above_the_gl_limit_is_refused_before_allocating(target: str) -> None:
    """A target one texel above GL_MAX_TEXTURE_SIZE raises BackendUnavailable naming the limit."""
    ctx = context.create_context()
    limits = context.Limits.of(ctx)
    ctx.release()
    scene, plan = _scene_and_plan(ALL_EFFECTS)
    too_big = limits.texture + 1
    if target == "output":
        plan = dataclasses.replace(plan, size=(too_big, 8))
    else:
        shadow = dataclasses.replace(plan.step("shadow"), size=(too_big, too_big))
        passes = tuple(shadow if p.name == "shadow" else p for p in plan.passes)
        plan = dataclasses.replace(plan, passes=passes)
    backend = moderngl_backend.ModernGLBackend()
    with pytest.raises(BackendUnavailable, match="GL_MAX_TEXTURE_SIZE") as error:
        backend.open(scene, plan)
    assert str(limits.texture) in str(error.value)
    assert backend.resources is None


def test_moderngl_is_inside_the_pin_of_its_internals() -> None:
    """The moderngl installed is inside internals.PIN (pyproject.toml pins the same range) and
    has every private attribute internals.py uses: else this fails naming the pin to revisit."""
    import importlib.metadata
    import tomllib
    from pathlib import Path

    import moderngl
    from packaging.requirements import Requirement
    from packaging.specifiers import SpecifierSet

    from mfpipe_moderngl import internals

    installed = importlib.metadata.version("moderngl")
    pin = SpecifierSet(internals.PIN)
    assert installed in pin, (
        f"moderngl {installed} is outside the pin moderngl{internals.PIN} of "
        "backends/moderngl/mfpipe_moderngl/internals.py: check its private API use (mglo, "
        "mgl.InvalidObject, Context.__new__, vars(ctx)) against this version, then move PIN "
        "and the pin in backends/moderngl/pyproject.toml")
    backend_project = Path(__file__).parents[3] / "backends" / "moderngl" / "pyproject.toml"
    project = tomllib.loads(backend_project.read_text())
    pins = {r.name: r.specifier for r in map(Requirement, project["project"]["dependencies"])}
    assert pins["moderngl"] == pin, f"pyproject pins moderngl{pins['moderngl']}, internals {pin}"
    for path in internals.ATTRIBUTES:
        owner: object = moderngl
        for part in path.split("."):
            assert hasattr(owner, part), (
                f"moderngl {installed} has no moderngl.{path}, which internals.py (pinned "
                f"moderngl{internals.PIN}) uses: the pin is outgrown")
            owner = getattr(owner, part)


@needs_egl
def test_the_context_state_internals_copies_exists() -> None:
    """A context's vars() holds the attributes wrap_context copies into each wrapper."""
    from mfpipe_moderngl import internals

    ctx = context.create_context()
    try:
        missing = [a for a in internals.CONTEXT_STATE if a not in internals.context_state(ctx)]
        assert not missing, (f"moderngl.Context has no {missing} in vars(): internals.py "
                             f"(pinned moderngl{internals.PIN}) is outgrown")
        assert not internals.released(ctx)
    finally:
        ctx.release()
    assert internals.released(ctx)
