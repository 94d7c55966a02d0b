"""The viewer's live pipeline file, effect controls and save, without a browser (aiohttp's test
client, the renderer inline as in tests/mfpipe/viewer/test_viewer_server.py): a broken save of
the file is told to the page with its field path and line and changes nothing, a good one is
rendered with the page's camera kept unless the file moved the camera; a toggle or slider
restarts the view at a fresh render of the changed pipeline, a bad value is an error; a saved
view comes as downloads whose YAML renders the saved image bit for bit."""

from __future__ import annotations

import asyncio
import copy
import json
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from aiohttp import ClientWebSocketResponse
from aiohttp.test_utils import TestClient, TestServer

import mfpipe
from mfpipe.imageio import read_image, write_image
from mfpipe.viewer import make_app
from mfpipe.viewer.frames import encode
from mfpipe.viewer.view import View
from mfpipe.viewer.watch import merged
from tests.mfpipe.viewer.test_viewer_server import (
    FRAMES,
    PIPELINE,
    QUIET,
    TOKEN,
    Inline,
    frames_until_done,
    message,
    pixels,
)

LIVE = {**PIPELINE, "effects": [*PIPELINE["effects"], {"type": "depth_of_field"}]}
"""The server tests' pipeline with every slider kind but the light's (antialiasing, SSAO, DoF)."""


def run_view(
    backend: str,
    test: Callable[[TestClient, ClientWebSocketResponse, View], Awaitable[None]],
    source: Path | None = None,
    data: dict[str, Any] = LIVE,
) -> None:
    """Run test with a page connected to a served View of source (else data), at frame n."""
    view = View(mfpipe.load(source or data), backend, executor=Inline(), source=source)

    async def main() -> None:
        async with TestClient(TestServer(make_app(view, TOKEN))) as client:
            ws = await client.ws_connect(f"/ws?token={TOKEN}")
            await frames_until_done(ws)
            await test(client, ws, view)
            await ws.close()

    asyncio.run(main())


async def downloads(ws: ClientWebSocketResponse, count: int) -> dict[str, bytes]:
    """The next count files the page is sent to download, by name."""
    files = {}
    while len(files) < count:
        announced = await message(ws, "file")
        files[announced["name"]] = await ws.receive_bytes(timeout=60)
        assert len(files[announced["name"]]) == announced["bytes"]
    return files


async def settled(ws: ClientWebSocketResponse, view: View, version: int) -> bytes:
    """The image of frame n of a view newer than version (each frame acknowledged)."""
    while True:
        await ws.send_json({"type": "ack"})
        got = await frames_until_done(ws)
        meta, data = got[-1]
        if meta["version"] > version:
            return data


def fresh(data: dict[str, Any], backend: str) -> np.ndarray:
    """A fresh render of pipeline data, encoded as the page's PNG and decoded."""
    return pixels(encode(mfpipe.render(data, backend).image, "png"))


def test_merged_keeps_the_pages_parts_the_file_left() -> None:
    """The file's new pipeline, with camera, light and effects from the page where the file's
    own were unchanged; a part the file changed is the file's."""
    file = mfpipe.load(LIVE).model_dump()
    page = copy.deepcopy(file)
    page["scene"]["camera"]["eye"] = [5.0, -5.0, 5.0]
    page["effects"][1]["radius"] = 0.3
    new = copy.deepcopy(file)
    new["frames"] = 7
    out = merged(file, new, page)
    assert out["frames"] == 7 and out["scene"]["camera"]["eye"] == [5.0, -5.0, 5.0]
    assert out["effects"][1]["radius"] == 0.3
    new["scene"]["camera"]["fov"] = 50.0
    new["effects"][1]["intensity"] = 2.0
    out = merged(file, new, page)
    assert out["scene"]["camera"] == new["scene"]["camera"]
    assert out["effects"] == new["effects"]


def test_live_file_error_then_good_saves(backend: str, tmp_path: Path) -> None:
    """A save with a bad field: a file_error naming the field and its line, and no new view; a
    good save after it clears the error and renders the new file with the page's camera (it
    orbited) kept; a save that changes the camera: the file's camera wins; a save that changes
    no value (a comment) starts no new view."""
    path = tmp_path / "live.yaml"
    path.write_text(yaml.safe_dump(LIVE))

    async def test(client: TestClient, ws: ClientWebSocketResponse, view: View) -> None:
        await ws.send_json({"type": "ack"})
        await ws.send_json({"type": "orbit", "dx": 40, "dy": 10})
        await settled(ws, view, 0)
        camera, version = dict(view.data["scene"]["camera"]), view.version
        broken = json.loads(json.dumps(LIVE))
        broken["scene"]["camera"] = {"fov": -5}
        path.write_text(yaml.safe_dump(broken))
        error = await message(ws, "file_error")
        assert "scene.camera.fov" in error["message"] and "line" in error["message"]
        assert view.version == version
        good = json.loads(json.dumps(LIVE))
        good["effects"][1]["radius"] = 0.3
        path.write_text(yaml.safe_dump(good))
        await message(ws, "file_ok")
        image = await settled(ws, view, version)
        assert view.data["scene"]["camera"] == camera and view.file_error is None
        assert view.data["effects"][1]["radius"] == 0.3
        assert np.array_equal(pixels(image), fresh(view.data, backend))
        good["scene"]["camera"] = {"fov": 50.0}
        path.write_text(yaml.safe_dump(good))
        image = await settled(ws, view, view.version)
        assert view.data["scene"]["camera"]["eye"] == "auto"
        assert view.data["scene"]["camera"]["fov"] == 50.0
        assert np.array_equal(pixels(image), fresh(good, backend))
        version = view.version
        path.write_text("# a comment changes no value\n" + yaml.safe_dump(good))
        await message(ws, "file_ok")
        assert view.version == version  # nothing to draw again

    run_view(backend, test, source=path)


def test_effect_controls_restart_and_check_values(backend: str) -> None:
    """Toggling SSAO off and moving the depth of field's coc each start a new view that refines
    to a fresh render of the changed pipeline; bad messages (a value out of the schema's bounds,
    a string, an effect the pipeline lacks, a slider the effect lacks) are errors naming what is
    wrong, and start no view."""

    async def test(client: TestClient, ws: ClientWebSocketResponse, view: View) -> None:
        await ws.send_json({"type": "ack"})
        await ws.send_json({"type": "effect", "effect": "ssao", "enabled": False})
        off = await settled(ws, view, 0)
        assert view.data["effects"][1]["enabled"] is False
        assert np.array_equal(pixels(off), fresh(view.data, backend))
        coc = {"type": "effect", "effect": "depth_of_field", "name": "coc", "value": 0.08}
        await ws.send_json(coc)
        blurred = await settled(ws, view, 1)
        assert np.array_equal(pixels(blurred), fresh(view.data, backend))
        assert not np.array_equal(pixels(blurred), pixels(off))
        version = view.version
        bad = [
            ({"effect": "depth_of_field", "name": "coc", "value": 2}, "effects.2.coc"),
            ({"effect": "ssao", "name": "radius", "value": "big"}, "effect.value"),
            ({"effect": "soft_shadows", "enabled": True}, "no 'soft_shadows' effect"),
            ({"effect": "ssao", "name": "bias", "value": 0.1}, "no slider 'bias'"),
        ]
        for sent, said in bad:
            await ws.send_json({"type": "effect", **sent})
            assert said in (await message(ws, "error"))["message"]
        assert view.version == version and view.data["effects"][2]["coc"] == 0.08

    run_view(backend, test)


def test_light_sliders_move_the_light(backend: str) -> None:
    """With soft shadows: the azimuth slider turns the light's direction (elevation kept) and
    the view refines to a fresh render of it; angular_radius sets the light's."""
    data = {**PIPELINE, "effects": [{"type": "soft_shadows", "map_size": 256}]}

    async def test(client: TestClient, ws: ClientWebSocketResponse, view: View) -> None:
        controls = view.controls_message()["controls"][0]
        assert [s["name"] for s in controls["sliders"]] == [
            "azimuth",
            "elevation",
            "angular_radius",
        ]
        elevation = controls["sliders"][1]["value"]
        await ws.send_json({"type": "ack"})
        for name, value in (("azimuth", 30.0), ("angular_radius", 5.0)):
            sent = {"type": "effect", "effect": "soft_shadows", "name": name, "value": value}
            version = view.version  # before sending: the server may take it while it is sent
            await ws.send_json(sent)
            image = await settled(ws, view, version)
        sliders = view.controls_message()["controls"][0]["sliders"]
        assert [s["value"] for s in sliders] == pytest.approx([30.0, elevation, 5.0])
        assert view.data["scene"]["light"]["angular_radius"] == 5.0
        assert np.array_equal(pixels(image), fresh(view.data, backend))

    run_view(backend, test, data=data)


def test_save_sends_a_view_that_renders_the_same(backend: str, tmp_path: Path) -> None:
    """After an orbit, a focus click and a coc change, at rest at frame n: save sends the page
    view-001.png and view-001.yaml to download (nothing is written on the server); the YAML
    holds the camera's eye and target and the focal distance, and rendering it gives the saved
    image and the page's PNG bit for bit; a second save (EXR) takes the next number; a bad
    format is an error."""

    async def test(client: TestClient, ws: ClientWebSocketResponse, view: View) -> None:
        await ws.send_json({"type": "ack"})
        await ws.send_json({"type": "orbit", "dx": 30, "dy": 5})
        await settled(ws, view, 0)
        coc = {"type": "effect", "effect": "depth_of_field", "name": "coc", "value": 0.05}
        await ws.send_json(coc)
        await settled(ws, view, 1)
        await ws.send_json({"type": "focus", "u": 0.5, "v": 0.5})
        shown = await settled(ws, view, 2)
        await ws.send_json({"type": "save", "format": "png"})
        files = await downloads(ws, 2)
        assert sorted(files) == ["view-001.png", "view-001.yaml"]
        for name, data in files.items():
            (tmp_path / name).write_bytes(data)
        saved = yaml.safe_load(files["view-001.yaml"])
        camera = saved["scene"]["camera"]
        assert camera["eye"] == list(view.data["scene"]["camera"]["eye"])
        assert camera["target"] == list(view.data["scene"]["camera"]["target"])
        assert saved["effects"][2]["focal_distance"] == view.data["effects"][2]["focal_distance"]
        assert saved["output"]["path"] == "view-001.render.png"
        rendered = mfpipe.render(tmp_path / "view-001.yaml", backend).image
        write_image(tmp_path / "rendered.png", rendered)
        saved_image = read_image(tmp_path / "view-001.png")[0]
        assert np.array_equal(saved_image, read_image(tmp_path / "rendered.png")[0])
        assert np.array_equal(pixels(shown), pixels(encode(rendered, "png")))
        await ws.send_json({"type": "save", "format": "exr"})
        files = await downloads(ws, 2)
        assert sorted(files) == ["view-002.exr", "view-002.yaml"]
        (tmp_path / "view-002.exr").write_bytes(files["view-002.exr"])
        assert np.array_equal(read_image(tmp_path / "view-002.exr")[0][..., :3], rendered[..., :3])
        await ws.send_json({"type": "save", "format": "gif"})
        assert "'png' or 'exr'" in (await message(ws, "error"))["message"]

    run_view(backend, test)


def test_no_page_no_accumulation(backend: str) -> None:
    """With no page connected the view draws frame 0 and waits (a page that connects gets that
    frame at once); once one connects it refines to n."""
    view = View(mfpipe.load(LIVE), backend, executor=Inline())

    async def main() -> None:
        async with TestClient(TestServer(make_app(view, TOKEN))) as client:
            await asyncio.sleep(QUIET)
            assert view.renderers is not None and view.renderers.full.frame == 1
            ws = await client.ws_connect(f"/ws?token={TOKEN}")
            got = await frames_until_done(ws)
            assert got[0][0]["frame"] == 1 and got[-1][0]["frame"] == FRAMES
            await ws.close()

    asyncio.run(main())


def test_an_auto_radius_slider_starts_at_the_resolved_radius(backend: str) -> None:
    """SSAO with radius auto (the built-in pipeline's): its slider shows the radius the plan
    resolved, and moving it sets a number, the slider's range kept from the auto value."""
    data = {**PIPELINE, "effects": [{"type": "ssao"}]}

    async def test(client: TestClient, ws: ClientWebSocketResponse, view: View) -> None:
        resolved = view.renderers.full.plan.scene["auto"]["ssao radius"]
        (slider,) = view.controls_message()["controls"][0]["sliders"]
        assert slider["value"] == pytest.approx(resolved)
        await ws.send_json({"type": "ack"})
        version = view.version
        await ws.send_json(
            {"type": "effect", "effect": "ssao", "name": "radius", "value": 2.0 * resolved}
        )
        image = await settled(ws, view, version)
        (moved,) = view.controls_message()["controls"][0]["sliders"]
        assert moved["value"] == pytest.approx(2.0 * resolved)
        assert (moved["min"], moved["max"]) == (slider["min"], slider["max"])
        assert np.array_equal(pixels(image), fresh(view.data, backend))

    run_view(backend, test, data=data)
