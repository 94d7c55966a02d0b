"""Renderer.update derives what changed from the pipelines: after it the image equals a fresh
render of the new pipeline bit for bit, and only the passes that depend on the change re-ran."""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import pytest

import mfpipe
from mfpipe.scheduler import changes
from tests.helpers import TWO_BOXES, boxes_pipeline

BOXES = TWO_BOXES
ALL_EFFECTS = [
    {"type": "antialiasing"},
    {"type": "depth_of_field", "coc": 0.01},
    {"type": "ssao", "radius": 0.6, "samples_per_frame": 4},
    {"type": "soft_shadows", "map_size": 256, "bias": 0.02},
]


def effect(data: dict, kind: str) -> dict:
    """The effect entry of the given type in a pipeline dict."""
    return next(e for e in data["effects"] if e["type"] == kind)


def move_camera(data: dict) -> None:
    """Orbit: a new azimuth and elevation."""
    data["scene"]["camera"] = {"azimuth": 25.0, "elevation": 50.0}


def ssao_radius(data: dict) -> None:
    """A wider occlusion radius."""
    effect(data, "ssao")["radius"] = 1.2


def move_light(data: dict) -> None:
    """Another sun direction."""
    data["scene"]["light"] = {"direction": [0.6, -0.3, 1.0]}


def coc(data: dict) -> None:
    """A larger circle of confusion."""
    effect(data, "depth_of_field")["coc"] = 0.03


def resize(data: dict) -> None:
    """Another output size."""
    data["output"]["size"] = [40, 30]


EDITS: dict[str, tuple[Callable[[dict], None], set[str]]] = {
    "camera": (move_camera, {"camera"}),
    "ssao_radius": (ssao_radius, {"ssao"}),
    "light": (move_light, {"light"}),
    "coc": (coc, {"depth_of_field"}),
    "size": (resize, {"size"}),
}


def edited(data: dict, edit: Callable[[dict], None]) -> dict:
    """A deep copy of the pipeline dict with the edit applied."""
    new = copy.deepcopy(data)
    edit(new)
    return new


@pytest.mark.parametrize("name", sorted(EDITS))
def test_update_equals_fresh_render(backend: str, name: str) -> None:
    """Run 4 of 6 frames, update to the edited pipeline, run to the end: bit for bit a fresh
    Renderer of the edited pipeline; update returns the change the edit made."""
    edit, expected = EDITS[name]
    data = boxes_pipeline(BOXES, frames=6, effects=ALL_EFFECTS)
    new = edited(data, edit)
    with mfpipe.Renderer(data, backend) as renderer:
        renderer.step(4)
        assert renderer.update(new) == expected
        assert renderer.frame == 0
        renderer.run()
        image = renderer.image()
    with mfpipe.Renderer(new, backend) as fresh:
        fresh.run()
        reference = fresh.image()
    assert not np.array_equal(image, mfpipe.render(data, backend).image) or name == "size"
    assert image.shape == reference.shape
    assert np.array_equal(image, reference)


@pytest.mark.parametrize("hint", [set(), {"ssao"}])
def test_wrong_hint_keeps_no_stale_geometry(backend: str, hint: set[str]) -> None:
    """A camera change passed with the hint {} or {"ssao"}: the derived change set still
    re-runs the geometry (before, the old G-buffer stayed: max difference 0.99)."""
    data = boxes_pipeline(BOXES, frames=4, effects=ALL_EFFECTS)
    new = edited(data, move_camera)
    with mfpipe.Renderer(data, backend) as renderer:
        renderer.run()
        acted = renderer.invalidate(hint, new)
        renderer.run()
        image = renderer.image()
    assert acted == hint | {"camera"}
    assert np.array_equal(image, mfpipe.render(new, backend).image)


STILL_EFFECTS = [
    {"type": "ssao", "radius": 0.6, "samples_per_frame": 4},
    {"type": "soft_shadows", "map_size": 256, "bias": 0.02},
]
"""With frames: 1 nothing varies per frame: every pass runs once, so what re-runs after an
update is only what the change touched."""


@pytest.mark.parametrize("name", ["camera", "ssao_radius", "light"])
def test_only_dependent_passes_rerun(backend: str, name: str) -> None:
    """Profiled pass runs after an update are the plan's rerun of the change's CHANGES entry
    (camera: geometry and what reads it; ssao: not geometry nor the shadow map; light: not
    geometry nor ssao), and the image equals a fresh render."""
    edit, _ = EDITS[name]
    data = boxes_pipeline(BOXES, effects=STILL_EFFECTS)
    new = edited(data, edit)
    with mfpipe.Renderer(data, backend, profile=True) as renderer:
        renderer.run()
        every = {p.name for p in renderer.plan.passes}
        assert {k: len(v) for k, v in renderer.backend.pass_times.items()} == dict.fromkeys(
            every, 1
        )
        renderer.backend.pass_times.clear()
        (change,) = renderer.update(new)
        renderer.run()
        ran = set(renderer.backend.pass_times)
        plan = renderer.plan
        image = renderer.image()
    assert ran == plan.rerun(mfpipe.plan.CHANGES[change], ())
    assert all(len(v) == 1 for v in renderer.backend.pass_times.values())
    skipped = {"camera": set(), "ssao": {"geometry", "shadow"}, "light": {"geometry", "ssao"}}
    assert skipped[change] <= every - ran
    assert "accumulate" in ran and ("geometry" in ran) == (change == "camera")
    assert np.array_equal(image, mfpipe.render(new, backend).image)


def test_changes_names_each_part() -> None:
    """changes() names camera, light, scene, each effect, accumulation, size and frames, and
    nothing for an output path or the backend list (no pixel moves)."""
    data = boxes_pipeline(BOXES, frames=6, effects=ALL_EFFECTS)
    base = mfpipe.load(data)
    cases = {
        "scene": lambda d: d["scene"].update(background=[0.2, 0.2, 0.2]),
        "accumulation": lambda d: d.update(accumulation={"format": "rgba16f"}),
        "frames": lambda d: d.update(frames=8),
        "soft_shadows": lambda d: effect(d, "soft_shadows").update(enabled=False),
        "antialiasing": lambda d: d["effects"].pop(0),
    }
    for expected, edit in cases.items():
        assert changes(base, mfpipe.load(edited(data, edit))) == {expected}
    for _, (edit, expected) in EDITS.items():
        assert changes(base, mfpipe.load(edited(data, edit))) == expected
    quiet = edited(
        data, lambda d: d.update(backends=["warp"], output={"size": [64, 48], "path": "x.png"})
    )
    assert changes(base, mfpipe.load(quiet)) == set()
