"""Shading terms: every term a rule can plan has its GLSL and its warp function, side by side
under the effect's type, and each twin takes exactly the inputs the rule's Term declares."""

from __future__ import annotations

import importlib
import re

import pytest

import mfpipe
from mfpipe import effects
from mfpipe.contract import Plan, Term
from mfpipe.errors import BackendUnavailable
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from tests.helpers import TWO_BOXES, boxes_pipeline, warns_if


def planned_terms() -> list[tuple[Plan, Term]]:
    """Each rule's terms, planned with its effect alone on the two boxes (a soft light)."""
    found = []
    for rule in effects.RULES:
        data = boxes_pipeline(TWO_BOXES, effects=[{"type": rule.type}], frames=4,
                              scene={"light": {"angular_radius": 2}})
        pipeline = mfpipe.load(data)
        with warns_if(rule.type == "fog", "nothing varies per frame"):  # fog alone is still
            plan = make_plan(pipeline, prepare_scene(pipeline.scene))
        found += [(plan, term) for term in plan.terms]
    return found


TERMS = planned_terms()


def test_the_rules_plan_terms_of_their_own_types_in_every_slot() -> None:
    """Each planned term names its rule's effect type; the ambient and sun slots each have at
    least one effect, and no two terms of a plan share a uniform name."""
    assert {term.slot for _, term in TERMS} >= {"ambient", "sun"}
    assert {term.effect for _, term in TERMS} <= set(effects.BY_TYPE)
    for plan, _ in TERMS:
        names = [name for term in plan.terms for name in (*term.uniforms, *term.frame)]
        assert len(names) == len(set(names))


@pytest.mark.parametrize("planned", TERMS, ids=lambda pt: pt[1].effect)
def test_each_term_has_its_glsl_and_its_warp_function(planned: tuple[Plan, Term]) -> None:
    """moderngl: terms/<effect>.py defines <effect>_term with its slot's signature and reads
    what the Term declares by name; warp: terms/<effect>.py has Inputs with exactly the Term's
    uniforms, frame streams and buffers, and a warp function `term`."""
    plan, term = planned
    glsl = importlib.import_module(f"mfpipe_moderngl.terms.{term.effect}").GLSL
    extra = ", vec3 rgb" if term.slot == "colour" else ""
    returns = "vec3" if term.slot == "colour" else "float"
    assert re.search(rf"{returns} {term.effect}_term\(Surface surface{extra}\)", glsl)
    for name in (*term.uniforms, *term.frame):
        assert re.search(rf"\b{name}\b", glsl), name
    for name in term.reads:
        pixel = plan.writer(name).size is None
        assert re.search(rf"\bread_{name}\(" if pixel else rf"\b{name}\b", glsl), name

    import warp as wp

    module = importlib.import_module(f"mfpipe_warp.terms.{term.effect}")
    assert set(module.Inputs.vars) == {*term.uniforms, *term.frame, *term.reads}
    assert isinstance(module.term, wp.Function)


def test_a_term_without_code_is_refused_naming_the_module() -> None:
    """An effect type without a term module on a backend: BackendUnavailable naming it."""
    from mfpipe_moderngl.terms import snippet
    from mfpipe_warp.terms import module

    with pytest.raises(BackendUnavailable, match=re.escape("mfpipe_moderngl.terms.probe")):
        snippet("probe")
    with pytest.raises(BackendUnavailable, match=re.escape("mfpipe_warp.terms.probe")):
        module("probe")
