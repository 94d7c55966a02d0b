"""The planner: only the passes the effects need, n = 1 when nothing varies, samples in float64."""

from __future__ import annotations

import numpy as np
import pytest

from mfpipe import load
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene

from .conftest import boxes_pipeline

BOXES = [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2}]


def plan_of(effects: list[dict], frames: int = 16, **top: object):
    """The plan of the one-box pipeline with these effects."""
    pipeline = load(boxes_pipeline(BOXES, effects=effects, frames=frames, **top))
    return make_plan(pipeline, prepare_scene(pipeline.scene))


def names(plan) -> list[str]:
    return [p.name for p in plan.passes]


def test_no_effects_plans_one_frame_and_warns() -> None:
    """Nothing varies per frame: rendering more frames would only repeat the same image."""
    with pytest.warns(UserWarning, match="nothing varies per frame"):
        plan = plan_of([], frames=32)
    assert plan.frames == 1 and names(plan) == ["geometry", "shade", "accumulate"]


def test_pipeline_without_ssao_has_no_ssao_pass() -> None:
    """No SSAO effect: no SSAO pass and no SSAO samples."""
    plan = plan_of([{"type": "antialiasing"}, {"type": "soft_shadows"}])
    assert "ssao" not in names(plan) and plan.samples.ssao.shape == (16, 0, 2)
    assert plan.has("shadow")


def test_disabled_effect_is_not_simulated() -> None:
    """enabled: false keeps the entry in the file but plans nothing for it."""
    with pytest.warns(UserWarning):
        plan = plan_of([{"type": "ssao", "enabled": False}])
    assert names(plan) == ["geometry", "shade", "accumulate"]


def test_ssao_only_reruns_only_ssao_and_later_passes() -> None:
    """Geometry does not vary, so it is rendered in frame 0 and reused."""
    plan = plan_of([{"type": "ssao"}])
    assert plan.dirty(0) == {"geometry", "ssao", "shade", "accumulate"}
    for i in range(1, plan.frames):
        assert plan.dirty(i) == {"ssao", "shade", "accumulate"}


def test_hard_shadows_render_the_shadow_map_once() -> None:
    """angular_radius 0: the light does not move, the shadow map is kept after frame 0."""
    plan = plan_of(
        [{"type": "antialiasing"}, {"type": "soft_shadows"}], scene={"light": {"angular_radius": 0}}
    )
    assert "shadow" in plan.dirty(0) and "shadow" not in plan.dirty(1)
    assert "geometry" in plan.dirty(1)


def test_zero_coc_disables_depth_of_field() -> None:
    """A zero circle of confusion means no lens: no lens offsets, and a note says so."""
    with pytest.warns(UserWarning):
        plan = plan_of([{"type": "depth_of_field", "coc": 0}])
    assert plan.frames == 1 and not plan.samples.coc.any()
    assert any("coc = 0" in note for note in plan.notes)


def test_aa_offsets_are_subpixel_ndc_offsets() -> None:
    """ndc_offset = 2 * o / (W, H) with o in [-0.5, 0.5]^2 pixels."""
    plan = plan_of([{"type": "antialiasing"}], frames=64)
    pixels = plan.samples.ndc_offset * np.array(plan.size) / 2
    assert plan.samples.ndc_offset.dtype == np.float64
    assert np.all(np.abs(pixels) <= 0.5) and len(np.unique(pixels, axis=0)) == 64


def test_soft_shadow_light_directions_stay_in_the_cone() -> None:
    """Every jittered light direction lies within the light's angular radius."""
    plan = plan_of([{"type": "soft_shadows"}], frames=32, scene={"light": {"angular_radius": 5}})
    base = np.array([-0.4, -0.6, 1.0]) / np.linalg.norm([-0.4, -0.6, 1.0])
    angles = np.degrees(np.arccos(np.clip(plan.samples.light_dir @ base, -1, 1)))
    assert angles.max() <= 5.0 + 1e-9 and angles.max() > 2.0


def test_ssao_samples_follow_the_interleaving() -> None:
    """Frame i gets spiral samples s(j*n + i): alpha = (j*n + i + 0.5) / (m*n)."""
    plan = plan_of([{"type": "ssao", "samples_per_frame": 4}], frames=8)
    alpha = plan.samples.ssao[..., 1]
    expected = (np.arange(4)[None, :] * 8 + np.arange(8)[:, None] + 0.5) / 32
    np.testing.assert_allclose(alpha, expected)


def test_auto_camera_sees_the_whole_scene() -> None:
    """Auto framing: every corner of the data projects inside the image, in front of the eye."""
    plan = plan_of([{"type": "antialiasing"}])
    pipeline = load(boxes_pipeline(BOXES))
    scene = prepare_scene(pipeline.scene)
    lo, hi = scene.data_bounds
    corners = np.array(
        [[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    )
    clip = corners @ (plan.camera.proj @ plan.camera.view).T
    ndc = clip[:, :3] / clip[:, 3:]
    assert np.all(clip[:, 3] > 0) and np.all(np.abs(ndc) < 1.0)


def test_plan_description_lists_passes_and_when_they_run() -> None:
    """`mfpipe plan --json` content: passes with inputs and frame-0-only vs every frame."""
    summary = plan_of([{"type": "ssao"}]).describe()
    runs = {p["name"]: p["runs"] for p in summary["passes"]}
    assert runs == {
        "geometry": "frame 0 only",
        "ssao": "every frame",
        "shade": "every frame",
        "accumulate": "every frame",
    }
    assert summary["frames"] == 16


@pytest.mark.parametrize(
    ("fmt", "rounding", "limit"), [("rgba8", "nearest", 50), ("rgba16f", "nearest", 409)]
)
def test_warns_when_frames_exceed_what_the_format_resolves(fmt, rounding, limit) -> None:
    """Nearest rounding loses updates under half a step: 0.1 / (i + 1) < step / 2."""
    accumulation = {"format": fmt, "rounding": rounding}
    plan = plan_of([{"type": "antialiasing"}], frames=limit, accumulation=accumulation)
    assert not any("stops resolving" in n for n in plan.notes)
    with pytest.warns(UserWarning, match=f"after about {limit} frames"):
        plan_of([{"type": "antialiasing"}], frames=limit + 1, accumulation=accumulation)


def test_stochastic_rgba8_never_warns() -> None:
    """Stochastic rounding is unbiased: long runs keep converging in the mean."""
    accumulation = {"format": "rgba8", "rounding": "stochastic"}
    plan = plan_of([{"type": "antialiasing"}], frames=4096, accumulation=accumulation)
    assert not any("stops resolving" in n for n in plan.notes)


@pytest.mark.parametrize("kind", ["halton", "grid", "poisson"])
def test_effects_with_equal_kernels_are_decorrelated(kind: str) -> None:
    """AA, lens and light kernels of one type and seed shuffle independently: frame i's
    sub-pixel offset does not predict its lens offset (|correlation| < 0.35 over 64 frames;
    without separate streams halton and grid give exactly 1)."""
    kernel = {"type": kind, "seed": 0}
    plan = plan_of(
        [
            {"type": "antialiasing", "kernel": kernel},
            {"type": "depth_of_field", "kernel": kernel},
            {"type": "soft_shadows", "kernel": kernel},
        ],
        frames=64,
        scene={"light": {"angular_radius": 5}},
    )
    aa, lens = plan.samples.ndc_offset[:, 0], plan.samples.coc[:, 0]
    assert abs(np.corrcoef(aa, lens)[0, 1]) < 0.35
    assert abs(np.corrcoef(aa, plan.samples.light_dir[:, 0])[0, 1]) < 0.35
