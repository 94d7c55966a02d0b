"""Effects that cannot change the image are not simulated (issue 18): each zero-strength case
plans no pass for its effect, says why in the plan's notes, and renders the same bytes as the
same pipeline with the effect simulated; effects below what the output can show get a note."""

from __future__ import annotations

import re

import numpy as np
import pytest

import mfpipe
from mfpipe import effects
from mfpipe.cli import main
from mfpipe.contract import Plan
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from tests.helpers import TWO_BOXES, boxes_pipeline

BOXES = TWO_BOXES
ALL = [
    {"type": "antialiasing"},
    {"type": "depth_of_field", "coc": 0.01},
    {"type": "ssao", "radius": 0.5, "samples_per_frame": 4},
    {"type": "soft_shadows", "map_size": 256},
]

NO_OPS = {
    "ssao_intensity_0": ("ssao", {"ssao": {"intensity": 0}}, {}, "intensity is 0"),
    "ssao_bias_over_radius": ("ssao", {"ssao": {"bias": 0.5}}, {}, "bias 0.5 >= its radius"),
    "ssao_ambient_0": ("ssao", {}, {"ambient": 0}, "ambient is 0"),
    "shadows_light_intensity_0": ("soft_shadows", {}, {"intensity": 0}, "intensity 0"),
}
"""case -> (the pruned effect, effect changes, light changes, what its note says)."""


def pipeline_of(effect_changes: dict, light: dict, frames: int = 6) -> dict:
    """The boxes with all four effects, the given changes applied."""
    stack = [{**e, **effect_changes.get(e["type"], {})} for e in ALL]
    return boxes_pipeline(
        BOXES, effects=stack, frames=frames, scene={"light": {"angular_radius": 4, **light}}
    )


def plan_of(data: dict) -> Plan:
    pipeline = mfpipe.load(data)
    return make_plan(pipeline, prepare_scene(pipeline.scene))


def own_passes(kind: str) -> set[str]:
    rule = effects.BY_TYPE[kind]
    return {p.name for p in (*rule.passes_before, *rule.passes_after)}


@pytest.mark.parametrize("case", NO_OPS)
def test_a_zero_strength_effect_plans_no_pass_and_says_why(case: str) -> None:
    """The effect's passes and its sample stream are gone; the note names the effect and why."""
    kind, changes, light, why = NO_OPS[case]
    plan = plan_of(pipeline_of(changes, light))
    rule = effects.BY_TYPE[kind]
    assert not own_passes(kind) & {p.name for p in plan.passes}
    assert not set(rule.inputs) & plan.varying
    assert any(n.startswith(f"{kind} is not simulated: ") and why in n for n in plan.notes)
    full = plan_of(pipeline_of({}, {}))
    assert own_passes(kind) <= {p.name for p in full.passes}
    assert not any("is not simulated" in n for n in full.notes)


@pytest.mark.parametrize("case", NO_OPS)
def test_pruned_image_equals_the_simulated_one(
    backend: str, case: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Bit for bit: the pruned effect contributed exactly nothing (ao = 1, or a sun term of 0)."""
    kind, changes, light, _ = NO_OPS[case]
    data = pipeline_of(changes, light)
    pruned = mfpipe.render(data, backend=backend)
    rule = effects.BY_TYPE[kind]
    monkeypatch.setattr(type(rule), "no_op", lambda self, effect, pipeline: None)
    simulated = mfpipe.render(data, backend=backend)
    assert own_passes(kind) <= {p.name for p in simulated.plan.passes}
    assert not own_passes(kind) & {p.name for p in pruned.plan.passes}
    assert pruned.image.tobytes() == simulated.image.tobytes()
    assert np.ptp(pruned.image[..., :3]) > 0.1  # a picture, not a blank frame


def test_pruning_the_only_varying_effect_plans_one_frame() -> None:
    """SSAO alone at intensity 0 varies nothing: n = 1, with both notes."""
    data = boxes_pipeline(BOXES, effects=[{"type": "ssao", "intensity": 0}], frames=16)
    with pytest.warns(UserWarning, match="nothing varies per frame"):
        plan = plan_of(data)
    assert plan.frames == 1 and [p.name for p in plan.passes] == ["geometry", "shade", "accumulate"]
    assert any("ssao is not simulated" in n for n in plan.notes)
    assert any("nothing varies per frame" in n for n in plan.notes)


BELOW = {
    "depth_of_field": ({"depth_of_field": {"coc": 1e-7}}, {}, "depth_of_field blurs by at most"),
    "ssao": ({"ssao": {"radius": 1e-3, "bias": 0}}, {}, "ssao radius 0.001 is at most"),
    "soft_shadows": ({}, {"angular_radius": 1e-5}, "soft_shadows penumbrae are at most"),
}


@pytest.mark.parametrize("kind", BELOW)
def test_an_effect_below_the_output_is_simulated_with_a_note(kind: str) -> None:
    """Under a tenth of a pixel of blur (a pixel of SSAO radius) still plans the effect, and
    says so; the effects at their usual strength say nothing of the kind."""
    changes, light, note = BELOW[kind]
    with pytest.warns(UserWarning, match=re.escape(note)):  # shown as well as noted
        plan = plan_of(pipeline_of(changes, light))
    assert set(effects.BY_TYPE[kind].inputs) <= plan.varying
    assert any(n.startswith(note) for n in plan.notes)
    assert not any(n.startswith(note) for n in plan_of(pipeline_of({}, {})).notes)


def test_plan_command_prints_the_pruning_note(tmp_path, capsys) -> None:
    """`mfpipe plan` lists the note of a pruned effect."""
    import json

    path = tmp_path / "p.json"
    path.write_text(json.dumps(pipeline_of({}, {"intensity": 0})))
    assert main(["plan", str(path)]) == 0
    out = capsys.readouterr().out
    assert "note: soft_shadows is not simulated: the light has intensity 0" in out
    assert "  shadow " not in out
