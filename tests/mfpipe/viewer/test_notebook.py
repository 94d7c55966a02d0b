"""mfpipe.show in a notebook: a widget whose frames arrive as its model's state (no server, no
port), refining to frame n; messages of the front end (acknowledgements, orbit, rest, bad ones)
handled through the widget's comm; two shows side by side; stop; Result as a PNG; and a real
notebook run by nbclient on an ipykernel made for this interpreter, whose comm carries the
widget's frames.

The shows run in a fresh process (one per module, spawned): moderngl's one EGL context stays
current on the thread that made it, and earlier tests in this process render on the main thread,
while show renders on the viewer's render thread. A notebook's kernel is such a fresh process.
"""

from __future__ import annotations

import base64
import inspect
import io
import json
import multiprocessing
import subprocess
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import nbformat
import numpy as np
import pytest
from IPython.core.formatters import DisplayFormatter
from nbclient import NotebookClient
from PIL import Image

import mfpipe
from mfpipe.viewer.view import render_thread
from tests.helpers import TWO_BOXES, boxes_pipeline, require_available

FRAMES = 4
PIPELINE = boxes_pipeline(
    TWO_BOXES,
    frames=FRAMES,
    effects=[{"type": "antialiasing"}, {"type": "ssao", "radius": 0.6, "samples_per_frame": 4}],
)
WIDGET = "application/vnd.jupyter.widget-view+json"


def tell(shown: Any, content: dict[str, Any]) -> None:
    """A custom message of the widget's front end, as the kernel's comm hands it over."""
    data = {"method": "custom", "content": content}
    shown.comm.handle_msg({"content": {"data": data}, "buffers": []})


TELL = "from typing import Any\n" + inspect.getsource(tell)
"""tell, defined in a notebook's kernel."""


_WIDGET_RUNS: dict[str, dict[str, Any]] = {}
"""probe_widget's answer per backend (two tests read it)."""


def widget_run(fresh: ProcessPoolExecutor, backend: str) -> dict[str, Any]:
    """probe_widget(backend) in the fresh process, run once per backend."""
    if backend not in _WIDGET_RUNS:
        _WIDGET_RUNS[backend] = fresh.submit(probe_widget, backend).result(timeout=180)
    return _WIDGET_RUNS[backend]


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


def until(done: Callable[[], bool], what: str, timeout: float = 60.0) -> None:
    """Wait for done() (the views run on their own thread); a TimeoutError naming what."""
    deadline = time.monotonic() + timeout
    while not done():
        if time.monotonic() > deadline:
            raise TimeoutError(f"no {what} in {timeout:.0f} s")
        time.sleep(0.02)


def acknowledged_to_n(shown: Any) -> list[dict[str, Any]]:
    """Acknowledge each frame as a front end does once it drew it, up to frame n at full size;
    the metadata of every frame seen."""
    metas = [dict(shown.meta)]
    while shown.meta["frame"] < FRAMES or shown.meta["preview"]:
        seen = (shown.meta["version"], shown.meta["frame"])
        tell(shown, {"type": "ack"})
        until(lambda seen=seen: (shown.meta["version"], shown.meta["frame"]) != seen, "frame")
        metas.append(dict(shown.meta))
    return metas


def probe_widget(backend: str) -> dict[str, Any]:
    """In the fresh process: show PIPELINE, follow its frames to n, orbit while moving (a
    preview), rest (back to n), send a bad message; what the widget held at each step."""
    shown = mfpipe.show(PIPELINE, backend)
    try:
        first = {"meta": dict(shown.meta), "frame": shown.frame, "state": shown.get_state()}
        metas = acknowledged_to_n(shown)
        image = shown.image()
        fresh = render_thread().submit(lambda: mfpipe.render(PIPELINE, backend).image).result()
        done = {"frame": shown.frame, "bundle": shown._repr_mimebundle_()[0]}
        eye = shown.view.orbit.eye().tolist()
        with warnings.catch_warnings(record=True) as caught:  # the render thread's too
            warnings.simplefilter("always")
            tell(shown, {"type": "orbit", "dx": 60.0, "dy": 0.0, "moving": True})
            tell(shown, {"type": "ack"})
            until(lambda: shown.meta["preview"], "preview frame")
        moving = {
            "meta": dict(shown.meta),
            "eye": shown.view.orbit.eye().tolist(),
            "warnings": [str(w.message) for w in caught],
        }
        tell(shown, {"type": "rest"})
        rested = acknowledged_to_n(shown)[-1]
        told: list[dict[str, Any]] = []
        shown.send = lambda content, buffers=None: told.append(content)
        tell(shown, {"type": "orbit", "dx": "far"})
        until(lambda: bool(told), "error message")
        return {
            "first": first,
            "metas": metas,
            "image": image,
            "fresh": fresh,
            "done": done,
            "eye": eye,
            "moving": moving,
            "rested": rested,
            "told": told,
            "threads": [t.name for t in threading.enumerate()],
        }
    finally:
        shown.stop()


def probe_two(backend: str) -> dict[str, Any]:
    """In the fresh process: two shows of two sizes at once, each followed to frame n."""
    first = mfpipe.show(PIPELINE, backend)
    second = mfpipe.show(PIPELINE, backend, size="32x24")
    try:
        lasts = [acknowledged_to_n(shown)[-1] for shown in (first, second)]
        return {
            "ids": [first.model_id, second.model_id],
            "sizes": [first.size, second.size],
            "lasts": lasts,
            "shapes": [first.image().shape, second.image().shape],
            "loops": [t.name for t in threading.enumerate()].count("mfpipe-show"),
        }
    finally:
        first.stop()
        second.stop()


def probe_stop(backend: str) -> dict[str, Any]:
    """In the fresh process: show twice, stop the first (twice: no error), then what the first
    says and whether the second still refines."""
    first, second = mfpipe.show(PIPELINE, backend), mfpipe.show(PIPELINE, backend)
    try:
        first.stop()
        first.stop()
        try:
            first.image()
            error = ""
        except RuntimeError as exc:
            error = str(exc)
        return {
            "error": error,
            "comm": first.comm,
            "renderer": first.view.renderers,
            "second": acknowledged_to_n(second)[-1]["frame"],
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


def test_show_streams_frames_as_widget_state_to_frame_n(
    fresh: ProcessPoolExecutor, backend: str
) -> None:
    """show() returns once frame 1 is the widget's state (JPEG bytes of 64 x 48, with the ES
    module that draws it); each acknowledgement brings the next frame, up to the complete
    multi-frame as PNG, the same picture as a fresh render's; displayed, it is the widget and
    that PNG; one loop thread runs the shows."""
    got = widget_run(fresh, backend)
    first = got["first"]
    assert first["meta"]["frame"] == 1 and first["meta"]["format"] == "jpeg"
    assert pixels(first["frame"]).shape == (48, 64, 3)
    state = first["state"]
    assert (state["width"], state["height"]) == (64, 48) and state["frame"] == first["frame"]
    assert "export default" in state["_esm"] and 'model.send({ type: "ack" })' in state["_esm"]
    metas = got["metas"]
    assert [m["frame"] for m in metas][-1] == FRAMES and metas[-1]["format"] == "png"
    assert {m["backend"] for m in metas} == {backend}
    assert np.array_equal(got["image"], got["fresh"])
    assert np.array_equal(pixels(got["done"]["frame"]), srgb8(got["fresh"]))
    bundle = got["done"]["bundle"]
    assert set(bundle) == {WIDGET, "image/png", "text/plain"}
    assert bundle["image/png"] == got["done"]["frame"]
    assert got["threads"].count("mfpipe-show") == 1


def test_front_end_messages_move_the_view(fresh: ProcessPoolExecutor, backend: str) -> None:
    """An orbit drag from the front end moves the camera and brings a preview frame at half
    the size, with no warning of the preview's plan; its rest refines the new view to frame n
    at full size; a bad message is answered with an error message naming the field, and the
    view goes on."""
    got = widget_run(fresh, backend)
    moving = got["moving"]
    assert moving["meta"]["preview"] and moving["meta"]["size"] == [32, 24]
    assert not np.allclose(moving["eye"], got["eye"])
    assert moving["warnings"] == []  # its SSAO is under a pixel at half size: not told
    rested = got["rested"]
    assert (rested["frame"], rested["size"], rested["format"]) == (FRAMES, [64, 48], "png")
    assert rested["version"] > got["metas"][-1]["version"]
    (error,) = got["told"]
    assert error["type"] == "error" and "orbit.dx" in error["message"]


def test_two_shows_refine_side_by_side(fresh: ProcessPoolExecutor, backend: str) -> None:
    """Two shows at once (one loop thread), two widgets: each refines to frame n at its own
    size ('32x24' accepted)."""
    got = fresh.submit(probe_two, backend).result(timeout=180)
    assert got["ids"][0] != got["ids"][1]
    assert got["sizes"] == [(64, 48), (32, 24)]
    assert [(m["frame"], m["size"]) for m in got["lasts"]] == [
        (FRAMES, [64, 48]),
        (FRAMES, [32, 24]),
    ]
    assert got["shapes"] == [(48, 64, 4), (24, 32, 4)] and got["loops"] == 1


def test_stop_closes_the_widget_and_keeps_the_other(
    fresh: ProcessPoolExecutor, backend: str
) -> None:
    """After stop() (twice is fine) its renderer and its comm are closed, image() says it was
    stopped; the other show still refines to frame n."""
    got = fresh.submit(probe_stop, backend).result(timeout=180)
    assert got["renderer"] is None and got["comm"] is None and "stopped" in got["error"]
    assert got["second"] == FRAMES


def test_show_without_the_notebook_extra_names_it() -> None:
    """Without anywidget, mfpipe.show fails with one line naming the notebook extra."""
    code = "import sys; sys.modules['anywidget'] = None; import mfpipe; mfpipe.show"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 1
    assert done.stderr.strip().splitlines()[-1].endswith("pip install 'mfpipe[notebook]'")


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


ORBIT_CELL = """
import json, time
before = shown.view.orbit.eye().tolist()
tell(shown, {"type": "orbit", "dx": 60.0, "dy": 0.0, "moving": True})
tell(shown, {"type": "ack"})
deadline = time.monotonic() + 60
while not shown.meta.get("preview") and time.monotonic() < deadline:
    time.sleep(0.02)
print(json.dumps({"before": before, "after": shown.view.orbit.eye().tolist(),
                  "meta": shown.meta}))
"""


def widget_states(nb: Any) -> dict[str, Any]:
    """The widget models nbclient recorded from the kernel's comm messages, by model id."""
    return nb.metadata["widgets"]["application/vnd.jupyter.widget-state+json"]["state"]


@pytest.mark.slow
def test_notebook_shows_the_widget(kernel: str, tmp_path: Path, backend: str) -> None:
    """A notebook run by nbclient: the cell that calls mfpipe.show outputs the widget (and a
    PNG of 64 x 48); its model, with frame 1 as bytes, came over the kernel's comm; a message
    of the front end handed to the widget in the kernel orbits the camera and brings a preview;
    the cell that stops it closes the widget."""
    nb = nbformat.v4.new_notebook()
    show = f"import mfpipe\nshown = mfpipe.show({PIPELINE!r}, backend={backend!r})\nshown"
    sources = [show, TELL, ORBIT_CELL, "shown.stop()\nshown.comm is None"]
    nb.cells = [nbformat.v4.new_code_cell(source) for source in sources]
    client = NotebookClient(
        nb, kernel_name=kernel, timeout=60, resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    (result,) = [o for o in nb.cells[0].outputs if o["output_type"] == "execute_result"]
    model_id = result["data"][WIDGET]["model_id"]
    assert pixels(base64.b64decode(result["data"]["image/png"])).shape == (48, 64, 3)
    model = widget_states(nb)[model_id]
    assert model["model_name"] == "AnyModel" and "export default" in model["state"]["_esm"]
    (frame,) = [b for b in model["buffers"] if b["path"] == ["frame"]]
    assert pixels(base64.b64decode(frame["data"])).shape in ((48, 64, 3), (24, 32, 3))
    (printed,) = [o for o in nb.cells[2].outputs if o["output_type"] == "stream"]
    moved = json.loads(printed["text"])
    assert moved["meta"]["preview"] and moved["meta"]["size"] == [32, 24]
    assert not np.allclose(moved["before"], moved["after"])
    (closed,) = [o for o in nb.cells[3].outputs if o["output_type"] == "execute_result"]
    assert closed["data"]["text/plain"] == "True"
