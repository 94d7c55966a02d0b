"""Backend faults: no EGL, an old OpenGL, a missing warp device, sizes beyond the GL limits or
the memory: a clear error before any work, naming the limit; `mfpipe backends` says why."""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import ClassVar

import pytest
import yaml

from mfpipe import BackendUnavailable, plugins
from mfpipe.cli import main
from mfpipe.scheduler import Renderer
from tests.helpers import boxes_pipeline

ROOT = Path(__file__).parents[2]
BOX = {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}
NO_EGL = {"__EGL_VENDOR_LIBRARY_DIRS": "/nonexistent", "__EGL_VENDOR_LIBRARY_FILENAMES": ""}
"""An environment in which libglvnd finds no EGL vendor library: EGL has no display."""


def mfpipe(
    *args: str, env: dict[str, str] | None = None, limit_as: int | None = None, cwd: Path = ROOT
) -> subprocess.CompletedProcess:
    """`python -m mfpipe.cli ARGS` in a child process (optionally with an address-space cap)."""

    def cap() -> None:
        if limit_as is not None:
            resource.setrlimit(resource.RLIMIT_AS, (limit_as, limit_as))

    return subprocess.run(
        [sys.executable, "-m", "mfpipe.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env={**os.environ, **(env or {})},
        preexec_fn=cap,
    )


def pipeline_file(folder: Path, size: tuple[int, int] = (32, 24), **top: object) -> Path:
    """A small boxes pipeline written to folder/p.yaml."""
    data = boxes_pipeline([BOX], **top)
    data["output"] = {"size": list(size)}
    path = folder / "p.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.fixture
def gl_probe() -> Iterator[object]:
    """The moderngl context module, its availability cache cleared before and after."""
    from mfpipe_moderngl import context

    context._probe.cache_clear()
    yield context
    context._probe.cache_clear()


def test_without_egl_backends_says_why_and_render_fails_before_work(tmp_path: Path) -> None:
    """No EGL vendor library (a real child process): `mfpipe backends` lists moderngl as
    unavailable with the EGL reason and an install hint, warp as ready; `render --backend
    moderngl` exits 1 with that reason, no traceback, nothing written."""
    listed = mfpipe("backends", env=NO_EGL)
    assert listed.returncode == 0, listed.stderr
    states = {line.split()[0]: line for line in listed.stdout.splitlines()}
    assert states["moderngl"].split()[1] == "no" and "EGL" in states["moderngl"]
    assert "apt-get install" in states["moderngl"]
    assert states["warp"].split()[1] == "yes"
    out = tmp_path / "out.png"
    failed = mfpipe(
        "render",
        str(pipeline_file(tmp_path)),
        "-o",
        str(out),
        "--backend",
        "moderngl",
        "-q",
        env=NO_EGL,
    )
    assert failed.returncode == 1
    assert "no backend of moderngl can start here" in failed.stderr and "EGL" in failed.stderr
    assert "Traceback" not in failed.stderr and not out.exists()


def test_without_egl_the_next_preference_renders_and_says_why(tmp_path: Path) -> None:
    """Preferences [moderngl, warp] without EGL: warp renders, and stderr notes why moderngl
    was passed over."""
    out = tmp_path / "out.png"
    done = mfpipe("render", str(pipeline_file(tmp_path)), "-o", str(out), "-q", env=NO_EGL)
    assert done.returncode == 0, done.stderr
    assert "note: rendering on warp; cannot start here: moderngl (" in done.stderr
    assert out.exists()


@pytest.mark.warp
def test_failing_context_creation_is_reported_in_process(gl_probe, monkeypatch) -> None:
    """Context creation that raises (simulated): status says no with the cause, creating the
    backend raises BackendUnavailable, and a preference list falls back to warp."""
    from mfpipe_moderngl import backend as gl_backend

    def no_display() -> None:
        raise RuntimeError("eglGetDisplay failed (simulated)")

    monkeypatch.setattr(gl_probe, "create_context", no_display)
    monkeypatch.setattr(gl_backend, "create_context", no_display)
    (state,) = plugins.status(["moderngl"])
    assert not state.available and "eglGetDisplay failed (simulated)" in state.reason
    with pytest.raises(BackendUnavailable, match="moderngl: cannot create a headless OpenGL"):
        Renderer(boxes_pipeline([BOX]), "moderngl")
    with Renderer(boxes_pipeline([BOX]), ["moderngl", "warp"]) as renderer:
        assert renderer.backend.name == "warp"


class _OldContext:
    """A stand-in for a context of a driver that offers only OpenGL 3.3."""

    version_code = 330
    info: ClassVar[dict[str, str]] = {"GL_RENDERER": "FakeGL 3.3"}

    def release(self) -> None:
        """Nothing to release."""


def test_old_opengl_is_named_in_process(gl_probe, monkeypatch) -> None:
    """A driver whose context is OpenGL 3.3 (simulated): unavailable, the reason names the
    version found and the one needed."""
    monkeypatch.setattr(gl_probe, "create_context", _OldContext)
    (state,) = plugins.status(["moderngl"])
    assert not state.available
    assert f"OpenGL 3.3 found, {gl_probe._REQUIRED} core needed (FakeGL 3.3)" in state.reason


class _LibGLWithoutClipControl:
    """A libGL whose glClipControl entry point is missing (ctypes raises AttributeError)."""

    def glGetIntegerv(self, name: int, value: object) -> None:
        """Leaves the value as it is (0)."""


def test_missing_clip_control_is_named_in_process(gl_probe, monkeypatch) -> None:
    """A driver without a working glClipControl: unavailable, the reason names it and why."""
    monkeypatch.setattr(gl_probe, "_libgl", _LibGLWithoutClipControl)
    (state,) = plugins.status(["moderngl"])
    assert not state.available
    assert "glClipControl" in state.reason and "reversed-Z" in state.reason, state.reason


def test_old_opengl_is_named_by_a_real_driver(gl_probe, tmp_path: Path) -> None:
    """Mesa told to offer OpenGL 3.3 only (a real child process): moderngl is unavailable and
    its reason names the version offered and the one needed."""
    listed = mfpipe("backends", env={"MESA_GL_VERSION_OVERRIDE": "3.3"})
    states = {line.split()[0]: line for line in listed.stdout.splitlines()}
    assert states["moderngl"].split()[1] == "no"
    assert f"OpenGL >= {gl_probe._REQUIRED} core" in states["moderngl"], states["moderngl"]
    assert "offers OpenGL 3.3" in states["moderngl"], states["moderngl"]


def test_missing_warp_device_is_named_with_the_devices_there(tmp_path: Path) -> None:
    """warp:cuda:7: `backends` says it does not exist and lists the devices; render exits 1
    before any work and writes nothing; in process, BackendUnavailable."""
    listed = mfpipe("backends", "--backends", "warp:cuda:7,warp:cpu")
    lines = listed.stdout.splitlines()
    assert lines[0].split()[:2] == ["warp:cuda:7", "no"]
    assert "'cuda:7' does not exist here; devices: cpu" in lines[0]
    assert lines[1].split()[:2] == ["warp:cpu", "yes"]
    out = tmp_path / "out.png"
    failed = mfpipe(
        "render", str(pipeline_file(tmp_path)), "-o", str(out), "--backend", "warp:cuda:7", "-q"
    )
    assert failed.returncode == 1 and "cuda:7" in failed.stderr
    assert "Traceback" not in failed.stderr and not out.exists()
    with pytest.raises(BackendUnavailable, match="cuda:7"):
        Renderer(boxes_pipeline([BOX]), "warp:cuda:7")


@pytest.mark.gl
def test_size_above_the_gl_limits_is_refused_before_allocating(monkeypatch) -> None:
    """A GL driver whose GL_MAX_TEXTURE_SIZE is 256 (simulated; the real one here is the
    schema's maximum, 16384): 300x200 is refused naming the limit, nothing stays allocated;
    a shadow map above it is refused the same way."""
    from mfpipe_moderngl import backend as gl_backend
    from mfpipe_moderngl.context import Limits
    live_gl_objects = plugins._registered()["moderngl"].load().live_resources

    monkeypatch.setattr(Limits, "of", classmethod(lambda cls, ctx: cls(256, (256, 256), 256)))
    assert gl_backend.Limits is Limits
    data = boxes_pipeline([BOX])
    data["output"] = {"size": [300, 200]}
    with pytest.raises(BackendUnavailable, match=r"300x200 exceeds GL_MAX_TEXTURE_SIZE = 256"):
        Renderer(data, "moderngl")
    data["output"] = {"size": [64, 48]}
    data["effects"] = [{"type": "soft_shadows", "map_size": 512}]
    with pytest.raises(BackendUnavailable, match=r"shadow map size of 512x512 exceeds"):
        Renderer(data, "moderngl")
    assert live_gl_objects() == 0


@pytest.mark.warp
def test_size_above_the_warp_limit_is_refused_before_allocating(monkeypatch) -> None:
    """The warp rasterizer's own size limit (lowered to 256 to test it; the real one equals the
    schema's maximum): refused before any array is allocated, naming the limit."""
    from mfpipe_warp import backend as warp_backend
    live_warp_arrays = plugins._registered()["warp"].load().live_resources

    class Small(warp_backend.Limits):
        def __init__(self) -> None:
            super().__init__(max_size=256)

    monkeypatch.setattr(warp_backend, "Limits", Small)
    data = boxes_pipeline([BOX])
    data["output"] = {"size": [300, 200]}
    with pytest.raises(BackendUnavailable, match=r"300x200 exceeds 256 pixels per side"):
        Renderer(data, "warp")
    assert live_warp_arrays() == 0


def test_size_above_available_memory_is_a_clear_error(tmp_path: Path, backend: str) -> None:
    """16384x16384 untiled in a process capped at 6 GiB of address space (the memory is
    "available" to it; llvmpipe draws in host memory): exit 1 with one line about memory,
    naming --size, no traceback, nothing written."""
    out = tmp_path / "out.png"
    failed = mfpipe(
        "render",
        str(pipeline_file(tmp_path, (16384, 16384))),
        "-o",
        str(out),
        "--backend",
        backend,
        "--frames",
        "1",
        "--tile",
        "none",  # untiled (tile auto renders it in tiles, see test_tiles)
        "-q",
        limit_as=6 * 2**30,
    )
    assert failed.returncode == 1, failed.stderr[-2000:]
    (line,) = failed.stderr.splitlines()
    assert "not enough memory" in line and "--size" in line, line
    assert not out.exists()


def test_moderngl_out_of_memory_is_a_clear_error(tmp_path: Path) -> None:
    """12000x12000 on moderngl: llvmpipe refuses a texture of 2.1 GiB (GL_OUT_OF_MEMORY),
    which was an incomplete-framebuffer traceback; now one line naming the texture."""
    (state,) = plugins.status(["moderngl"])
    if not state.available and os.environ.get("CI"):
        pytest.fail(f"backend moderngl unavailable: {state.reason}")
    if "software" not in state.runs_on:  # a GPU driver may well allocate 2 GiB
        pytest.skip(f"the 2 GiB texture limit is llvmpipe's; here: {state.runs_on or state.reason}")
    out = tmp_path / "out.png"
    failed = mfpipe(
        "render", str(pipeline_file(tmp_path, (12000, 12000))), "-o", str(out),
        "--backend", "moderngl", "--frames", "1", "-q",
    )  # fmt: skip
    assert failed.returncode == 1, failed.stderr[-2000:]
    (line,) = failed.stderr.splitlines()
    assert "12000x12000 rgba32f texture (GL_OUT_OF_MEMORY)" in line and "--size" in line, line
    assert not out.exists()


def test_unloadable_backend_plugin_is_unavailable_not_fatal(monkeypatch, capsys) -> None:
    """warp failing to start (import error simulated): `mfpipe backends` still lists every
    backend, warp as no with the cause, and exits 0."""
    from mfpipe_warp import context as warp_context

    def broken() -> None:
        raise ImportError("libwarp.so: cannot open shared object file (simulated)")

    monkeypatch.setattr(warp_context, "warp", broken)
    assert main(["backends"]) == 0
    states = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert states["warp"].split()[1] == "no" and "(simulated)" in states["warp"]
    assert "pip install warp-lang" in states["warp"]
