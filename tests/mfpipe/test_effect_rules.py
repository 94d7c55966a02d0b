"""The effect rules: one per schema effect type, consistent with the plans they produce, and the
only place (with the schemas) that names an effect; plans from the rules equal the plans of the
isinstance chain they replaced, bit for bit."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import warnings
from pathlib import Path
from typing import get_args

import numpy as np
import pytest

import mfpipe
from mfpipe import accuracy, effects
from mfpipe.camera import camera_setup
from mfpipe.contract import FrameSamples, Plan, Uniform
from mfpipe.plan import CHANGES, core_streams, make_plan
from mfpipe.prepare import prepare_scene
from mfpipe_kernels import KINDS, api
from mfpipe_schemas import Effect, kernel

ROOT = Path(__file__).parents[2]
CORE = ["geometry", "shade", "accumulate"]
INPUTS = {"clip_offset", "lens_offset", "light", "ssao"}
"""The per-frame inputs a pass can take (streams of FrameSamples; light: light_dir and
light_view_proj)."""
BOXES = [
    {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2},
    {"x": 1.5, "y": 0.2, "width": 1, "depth": 1.5, "height": 1},
]
KERNEL = {"type": "halton", "seed": 3, "order": "centre_first"}
EDGE = {
    "nothing": {"effects": [], "frames": 8},
    "coc_zero": {"effects": [{"type": "depth_of_field", "coc": 0}], "frames": 8},
    "hard_light": {
        "effects": [{"type": "soft_shadows", "map_jitter": False}, {"type": "antialiasing"}],
        "scene": {"light": {"angular_radius": 0}},
        "frames": 8,
    },
    "ssao_sequential_seeded": {
        "effects": [
            {"type": "ssao", "samples_per_frame": 3, "kernel": {"order": "sequential", "seed": 5}}
        ],
        "frames": 8,
    },
    "kernels": {
        "effects": [
            {"type": "antialiasing", "kernel": KERNEL},
            {"type": "depth_of_field", "coc": 0.1, "focal_distance": 4, "kernel": KERNEL},
            {"type": "soft_shadows", "map_size": 64, "bias": 0.001, "kernel": KERNEL},
        ],
        "scene": {"light": {"angular_radius": 4}},
        "frames": 32,
    },
    "one_frame": {"effects": [{"type": "antialiasing"}, {"type": "ssao"}], "frames": 1},
    "rgba8": {
        "effects": [{"type": "antialiasing"}],
        "frames": 60,
        "accumulation": {"format": "rgba8", "rounding": "nearest"},
    },
    "disabled": {
        "effects": [{"type": "ssao", "enabled": False}, {"type": "antialiasing"}],
        "frames": 4,
    },
}
"""Small pipelines for each branch a rule takes (still effects, n = 1, orders and seeds)."""
OLD_PLANS = {
    "example:airports": "84d0a837d7ff6a79",
    "example:bench_large": "fec69208217787a2",
    "example:bench_medium": "832aa445125b0b06",
    "example:bench_small": "23b32b9f8b919fc6",
    "example:foggy_city": "19527d1ada84c761",
    "example:montreal": "3cb05a89e8194952",
    "example:montreal_legend": "3cb05a89e8194952",
    "example:software_map": "8f2b93e057937eb3",
    "example:us_airports": "0e629b13d10e1b00",
    "example:voronoi": "7701425d9194bd14",
    "example:world": "ce03c568673d29a8",
    "edge:nothing": "3671ba3f5c4beaab",
    "edge:coc_zero": "3abf653f7546826c",
    "edge:hard_light": "d6e4fac19b79f7e6",
    "edge:ssao_sequential_seeded": "56847f5f186d15be",
    "edge:kernels": "080c9ef3684caa35",
    "edge:one_frame": "62fadb6ee27cd746",
    "edge:rgba8": "3e5d5d78f6b60c1b",
    "edge:disabled": "cc6de47e60ebe30f",
}
"""digest() of each case's plan as planned by make_plan's isinstance chain (commit a792171), on
this machine, then with the kernels centred and Poisson thrown on the torus (48de32b), the
shadow bias's slope term (edd90a1), the plan's scene summary and scale-aware auto defaults, and
the new examples (software_map maps examples/data, so it moves whenever a data file is added,
and with lines counting an unterminated last line: the .cpg and .prj files are drawn),
and the named streams and typed uniforms of the contributions (issue 24; every stream, uniform
and summary value equal to those before under the new names, checked by translating the names),
and the shadow map's sub-texel offsets (map_jitter: every case with soft shadows but
edge:hard_light, which turns them off), anti-aliasing's and depth of field's default kernel
golden_angle (issue 26: every case with either but edge:kernels, which names its kernels,
edge:coc_zero, without a lens, and edge:one_frame, whose one sample is the origin), and SSAO as
ambient occlusion (its uniforms: the view's rows, step length and radius in place of the Alchemy
terms; its pass's description; every case with SSAO); `python -m tests.mfpipe.test_effect_rules`
prints the current ones."""


def edge_pipeline(name: str) -> dict:
    spec = dict(EDGE[name])
    scene = {"layers": [{"type": "boxes", "boxes": BOXES}], **spec.pop("scene", {})}
    return {"scene": scene, "output": {"size": [64, 48]}, **spec}


def cases() -> dict[str, dict]:
    """Every example (the software map of examples/data, not of the checkout) and EDGE."""
    out = {}
    for path in sorted((ROOT / "examples").glob("*.yaml")):
        data = mfpipe.load(path).model_dump()
        if path.stem == "software_map":  # it maps the tree, which every commit moves
            data["scene"]["layers"][0]["source"]["path"] = str(ROOT / "examples" / "data")
        out[f"example:{path.stem}"] = data
    out.update({f"edge:{name}": edge_pipeline(name) for name in EDGE})
    return out


def plan_of(data: dict) -> Plan:
    pipeline = mfpipe.load(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return make_plan(pipeline, prepare_scene(pipeline.scene))


def digest(plan: Plan) -> str:
    """sha256 of everything a backend reads of a plan: the summary, every sample bit by stream
    name, the camera, the typed uniforms, the shading terms, the plan's numbers and which
    passes run in frames 0 and 1."""
    h = hashlib.sha256()
    h.update(json.dumps(plan.describe(), sort_keys=True).replace(str(ROOT), "ROOT").encode())
    streams = [plan.samples[name] for name in sorted(plan.samples.streams)]
    for a in (*streams, plan.camera.view, plan.camera.proj, plan.background):
        a = np.ascontiguousarray(a)
        h.update(str(a.shape).encode() + str(a.dtype).encode() + a.tobytes())
    numbers = {
        f.name: getattr(plan, f.name)
        for f in dataclasses.fields(plan)
        if isinstance(getattr(plan, f.name), int | float | str)
    }
    uniforms = {
        name: {key: [u.kind, u.value] for key, u in sorted(given.items())}
        for name, given in sorted(plan.uniforms.items())
    }
    terms = [
        [t.effect, t.slot, t.reads, t.frame, {k: [u.kind, u.value] for k, u in t.uniforms.items()}]
        for t in plan.terms
    ]
    fields = [
        sorted(plan.samples.streams),
        numbers,
        uniforms,
        terms,
        plan.size,
        sorted(plan.varying),
        plan.camera.target_distance,
        [plan.dirty(i) and sorted(plan.dirty(i)) for i in (0, 1)],
    ]
    h.update(json.dumps(fields, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def alone(rule: effects.EffectRule, frames: int = 8, **settings: object) -> Plan:
    """The plan of the two-box scene with this rule's effect alone."""
    data = edge_pipeline("nothing")
    data["effects"] = [{"type": rule.type, **settings}]
    data["frames"] = frames
    data["scene"]["light"] = {"angular_radius": 3}
    return plan_of(data)


def test_every_schema_effect_type_has_exactly_one_rule() -> None:
    """The Effect union's types and the registry's are the same, each rule once."""
    union = get_args(get_args(Effect)[0])
    assert [rule.schema for rule in effects.RULES] == list(union)
    assert sorted(effects.BY_TYPE) == sorted(m.model_fields["type"].default for m in union)
    assert len(effects.BY_TYPE) == len(effects.RULES)
    for rule in effects.RULES:  # the rule of type T is mfpipe.effects.T.RULE
        assert type(rule).__module__ == f"mfpipe.effects.{rule.type}"


def test_each_input_and_pass_belongs_to_one_rule() -> None:
    """Each per-frame input is varied by one rule; pass names are unique."""
    inputs = [s for rule in effects.RULES for s in rule.inputs]
    assert sorted(inputs) == sorted(INPUTS)
    names = [p.name for rule in effects.RULES for p in (*rule.passes_before, *rule.passes_after)]
    assert len(names) == len(set(names)) and not set(names) & set(CORE)


@pytest.mark.parametrize("rule", effects.RULES, ids=lambda r: r.type)
def test_a_rule_alone_plans_its_streams_passes_and_uniforms(rule: effects.EffectRule) -> None:
    """The effect alone: its streams vary, its passes exist around the core ones, what a change
    of it re-runs is in the plan, its passes take only streams, and every pass whose input it
    varies runs in every frame (an effect that varies nothing, like fog, plans one frame)."""
    plan = alone(rule)
    own = [p.name for p in rule.passes_before] + ["geometry"]
    own += [p.name for p in rule.passes_after] + ["shade", "accumulate"]
    assert [p.name for p in plan.passes] == own
    assert plan.varying == set(rule.inputs) and plan.frames == (8 if rule.inputs else 1)
    assert set(CHANGES[rule.type]) <= {p.name for p in plan.passes}
    for p in (*rule.passes_before, *rule.passes_after):
        assert set(p.inputs) <= INPUTS and set(p.reads) <= set(own)
    varied = {p.name for p in plan.passes if plan.varying & set(p.inputs)}
    assert bool(varied) == bool(rule.inputs)
    assert not varied or varied <= plan.dirty(1)


@pytest.mark.parametrize("rule", effects.RULES, ids=lambda r: r.type)
def test_a_rule_returns_only_declared_streams_and_uniforms(rule: effects.EffectRule) -> None:
    """samples() gives streams of n float64 rows of the declared shapes (the core's or its
    own, declared once); contribute() gives typed uniforms of its own passes or the core's."""
    pipeline = mfpipe.load({**edge_pipeline("kernels"), "effects": [{"type": rule.type}]})
    scene = prepare_scene(pipeline.scene)
    effect = pipeline.effects[0]
    camera = camera_setup(pipeline, scene)
    ctx = effects.Context(pipeline, scene, 32, rule.varying(effect, pipeline), camera)
    declared = {s.name: s for s in (*core_streams(pipeline), *rule.streams(effect, ctx))}
    assert len(declared) == len(core_streams(pipeline)) + len(rule.streams(effect, ctx))
    still = FrameSamples({name: np.repeat(s.still[None], 32, 0) for name, s in declared.items()})
    given = rule.samples(effect, ctx, still)
    for name, array in given.items():
        assert array.shape == (32, *declared[name].still.shape) and array.dtype == np.float64
    contributed = rule.contribute(effect, ctx, still.replace(given))
    own = {p.name for p in (*rule.passes_before, *rule.passes_after)}
    assert set(contributed.passes) <= own | set(CORE)
    for uniforms in contributed.passes.values():
        assert all(isinstance(u, Uniform) for u in uniforms.values())


def test_still_effects_vary_nothing_and_say_why() -> None:
    """coc = 0 plans no lens offsets (with its note); angular radius 0 without map_jitter one
    shadow map."""
    dof, shadows = effects.BY_TYPE["depth_of_field"], effects.BY_TYPE["soft_shadows"]
    plan = plan_of(edge_pipeline("coc_zero"))
    assert plan.frames == 1 and dof.still_note in plan.notes
    plan = plan_of(edge_pipeline("hard_light"))
    pipeline = mfpipe.load(edge_pipeline("hard_light"))
    assert shadows.varying(pipeline.effect("soft_shadows"), pipeline) == frozenset()
    assert "light" not in plan.varying
    assert "shadow" in plan.dirty(0) and "shadow" not in plan.dirty(1)


def test_changes_map_the_core_and_every_rule_to_passes() -> None:
    """camera, light and accumulation are the core's changes; each effect's come from its rule."""
    assert list(CHANGES) == ["camera", "light", *effects.BY_TYPE, "accumulation"]
    for rule in effects.RULES:
        assert CHANGES[rule.type] == rule.reruns


def test_dirty_frames_and_invalidation_share_one_rule() -> None:
    """dirty(i > 0) is rerun(()); a touched pass re-runs with everything that reads it."""
    plan = plan_of(edge_pipeline("hard_light"))
    assert plan.dirty(3) == plan.rerun(()) == {"geometry", "shade", "accumulate"}
    assert plan.rerun({"shadow"}, frozenset()) == {"shadow", "shade", "accumulate"}
    assert plan.rerun((), {"light"}) == {"shadow", "shade", "accumulate"}


@pytest.mark.parametrize("case", sorted(OLD_PLANS))
def test_plans_from_rules_equal_the_old_plans(case: str) -> None:
    """Every sample bit, uniform, note and pass of the examples and edge cases is unchanged."""
    assert digest(plan_of(cases()[case])) == OLD_PLANS[case]


def test_a_new_rule_plans_without_planner_changes(monkeypatch: pytest.MonkeyPatch) -> None:
    """A rule with its own screen-space pass, stream-free, with per-pass uniforms: make_plan
    places the pass after geometry, shading reads it, its uniforms land in Plan.uniforms."""
    from mfpipe.contract import Pass
    from mfpipe_schemas import SSAO

    class ProbeRule(effects.EffectRule):
        schema = SSAO  # stands in for a new schema type
        passes_after = (Pass("probe", (), ("geometry",), ("probe",), "a new pass"),)
        reruns = ("probe",)

        def contribute(self, effect, ctx, samples):
            radius = Uniform("float", effect.radius)
            return effects.Contribution(passes={"probe": {"radius": radius}}, notes=("probe",))

    rules = tuple(ProbeRule() if r.type == "ssao" else r for r in effects.RULES)
    monkeypatch.setattr(effects, "RULES", rules)
    data = {**edge_pipeline("nothing"), "effects": [{"type": "ssao", "radius": 0.5}]}
    plan = plan_of({**data, "effects": [*data["effects"], {"type": "antialiasing"}]})
    assert [p.name for p in plan.passes] == ["geometry", "probe", "shade", "accumulate"]
    assert plan.passes[2].reads == ("geometry", "probe")
    assert plan.uniforms["probe"] == {"radius": Uniform("float", 0.5)} and "probe" in plan.notes
    assert plan.dirty(1) == {"geometry", "probe", "shade", "accumulate"}


def test_kernel_names_are_defined_once() -> None:
    """The schema's literal is the kernel vocabulary: kernels make each name in both shapes,
    and the accuracy study sweeps exactly those."""
    names = get_args(kernel.KernelType)
    assert names == KINDS and tuple(api._SQUARE) == names and tuple(api._DISC) == names
    assert effects.KERNEL_SWEEP.options == names


def test_accuracy_sweeps_come_from_the_rules() -> None:
    """Each stack is swept by its rules' options and `off`; the one reference of a stack has
    every option that moves the limit at its most accurate setting."""
    data = mfpipe.load(edge_pipeline("kernels")).model_dump()
    stacks = accuracy.stacks(mfpipe.load(data))
    for stack, stack_data in stacks.items():
        got = {}
        for sweep, option, variant in accuracy.variants(stack_data, accuracy.SWEEPS):
            got.setdefault(sweep, []).append(option)
            assert mfpipe.load(variant)
            if option == accuracy.OFF:
                assert len(variant["effects"]) < len(stack_data["effects"]), (stack, sweep)
        own = {s.name for e in stack_data["effects"] for s in effects.rule_for(e).sweeps}
        assert set(got) == own | {"format"}, stack
        assert got["kernel"] == [*KINDS, accuracy.OFF]
    assert accuracy.SWEEPS == ("kernel", "format", "ssao_samples", "shadow_map")
    ssao = {"effects": [{"type": "ssao", "samples_per_frame": 4, "intensity": 1.5}]}
    assert accuracy.reference_data(ssao)["effects"][0]["samples_per_frame"] == 16
    linear = {"effects": [{"type": "ssao", "samples_per_frame": 4}]}  # intensity 1: m moves nothing
    assert accuracy.reference_data(linear)["effects"][0]["samples_per_frame"] == 4
    shadows = {"effects": [{"type": "soft_shadows", "map_size": 1024}]}
    assert accuracy.reference_data(shadows)["effects"][0]["map_size"] == 2048
    aa = {"effects": [{"type": "antialiasing"}]}
    assert accuracy.reference_data(aa) is aa


def test_the_planner_and_the_studies_name_no_effect() -> None:
    """Effect type strings appear in mfpipe/effects/ and schemas/mfpipe_schemas/, not in the
    planner, the scheduler, the references or the accuracy study; the contract, the backends'
    driver (and the registry and memory check beside it), the planner and the scheduler name
    no effect at all, not even in a comment; Plan has no field of an effect's."""
    pattern = re.compile(r"[\"'](" + "|".join(effects.BY_TYPE) + r")[\"']")
    paths = [ROOT / "mfpipe" / f"{name}.py" for name in ("plan", "scheduler", "references")]
    paths += [ROOT / "mfpipe" / "contract.py", *(ROOT / "mfpipe" / "accuracy").glob("*.py")]
    for path in paths:
        assert not pattern.search(path.read_text()), path
    words = re.compile(
        "|".join(["ssao", "coc", "shadow", "depth_of_field", "antialias", *effects.BY_TYPE]),
        re.IGNORECASE,
    )
    core = [
        "contract.py",
        "plan.py",
        "scheduler.py",
        "plugins/driver.py",
        "plugins/__init__.py",
        "plugins/memory.py",
    ]
    for name in core:
        found = [
            line for line in (ROOT / "mfpipe" / name).read_text().splitlines() if words.search(line)
        ]
        assert not found, (name, found)
    assert not [f.name for f in dataclasses.fields(Plan) if words.search(f.name)]


def test_rule_modules_are_small() -> None:
    """Every module of the effect rules and the planner stays under 400 lines."""
    paths = [*(ROOT / "mfpipe" / "effects").glob("*.py"), ROOT / "mfpipe" / "plan.py"]
    for path in paths:
        assert len(path.read_text().splitlines()) <= 400, path


if __name__ == "__main__":
    print(json.dumps({case: digest(plan_of(data)) for case, data in cases().items()}, indent=1))
