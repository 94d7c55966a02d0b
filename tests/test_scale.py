"""Scale-aware defaults (issue 17): auto lengths are shares of the scene scale, so the same
scene in metres at any size renders alike, and given numbers keep their meaning."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest

import mfpipe
from mfpipe.cli import main
from mfpipe.effects.soft_shadows import SHADOW_ROUNDING
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from mfpipe.scale import (
    HEIGHT_SHARE,
    SHADOW_BIAS_SHARE,
    SSAO_BIAS_SHARE,
    SSAO_RADIUS_SHARE,
    scene_scale,
)
from mfpipe.schemas import Pipeline
from mfpipe.sources import DataWarning

POINTS = {"x": [0.0, 3.0, 1.0, 4.0, 2.0, 0.5], "y": [0.0, 0.5, 2.0, 2.5, 1.2, 3.0]}
VALUES = [1.0, 4.0, 2.0, 8.0, 3.0, 5.0]
ALL_EFFECTS = [
    {"type": "antialiasing"},
    {"type": "depth_of_field"},
    {"type": "ssao"},
    {"type": "soft_shadows", "map_size": 512},
]


def voronoi_pipeline(scale: float, height: dict | None = None, **top: object) -> dict:
    """Six Voronoi cells with heights mapped from a field (range auto unless given), all
    coordinates times scale, every effect at its defaults, small output."""
    points = {
        "type": "inline",
        "x": [scale * v for v in POINTS["x"]],
        "y": [scale * v for v in POINTS["y"]],
        "fields": {"v": VALUES},
    }
    layer = {"type": "voronoi", "points": points, "height": height or {"field": "v"},
             "color": {"field": "v"}}  # fmt: skip
    pipeline: dict = {
        "scene": {"layers": [layer]},
        "effects": ALL_EFFECTS,
        "frames": 8,
        "output": {"size": [64, 48]},
    }
    pipeline.update(top)
    return pipeline


def plan_of(data: dict):
    """The plan of a pipeline dict (warnings kept out of the way)."""
    pipeline = Pipeline.model_validate(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return make_plan(pipeline, prepare_scene(pipeline.scene))


def test_a_scene_at_scale_1_and_1e4_renders_alike_with_defaults(backend: str) -> None:
    """All four effects and the mapped heights at their defaults: the same cells in metres and
    10^4 times larger give the same picture (the old absolute defaults, 1 m heights and a 1 m
    SSAO radius, flattened the large one)."""
    images = [
        mfpipe.render(voronoi_pipeline(scale), backend).image[..., :3] for scale in (1.0, 1e4)
    ]
    difference = np.abs(images[0] - images[1])
    assert np.ptp(images[0]) > 0.3  # a picture, not a blank frame
    assert float(difference.max()) < 1e-4  # measured: 6e-7 on both backends


@pytest.mark.parametrize("scale", [1.0, 1e4])
def test_auto_lengths_are_shares_of_the_scene_scale(scale: float) -> None:
    """SSAO radius and bias, the shadow bias (window depth) and the height range follow the
    data's horizontal diagonal."""
    plan = plan_of(voronoi_pipeline(scale))
    diagonal = plan.scene["scale"]
    assert diagonal == pytest.approx(scale * math.hypot(4.4, 3.4))  # the box grown by 5 % of 4
    assert plan.ssao_radius == pytest.approx(SSAO_RADIUS_SHARE * diagonal)
    assert plan.ssao_bias == pytest.approx(SSAO_BIAS_SHARE * plan.ssao_radius)
    assert plan.shadow_bias == pytest.approx(SHADOW_BIAS_SHARE + SHADOW_ROUNDING)
    low, high = plan.scene["auto"]["layer 1 (voronoi) height range"]
    assert (low, high) == pytest.approx((0.0, HEIGHT_SHARE * diagonal))
    assert plan.scene["extent"]["z"][1] == pytest.approx(high)  # the tallest cell reaches it


def test_given_numbers_keep_their_meaning() -> None:
    """Explicit radius, biases and height range are world units, as before."""
    effects = [
        {"type": "ssao", "radius": 0.7, "bias": 0.02},
        {"type": "soft_shadows", "bias": 0.15},
    ]
    height = {"field": "v", "range": [0.5, 2.0]}
    data = voronoi_pipeline(1.0, height, effects=effects)
    plan = plan_of(data)
    assert (plan.ssao_radius, plan.ssao_bias) == (0.7, 0.02)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lo, hi = prepare_scene(Pipeline.model_validate(data).scene).bounds
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    assert plan.shadow_bias == 0.15 / (2.0 * radius) + SHADOW_ROUNDING
    assert plan.scene["extent"]["z"] == pytest.approx([0.0, 2.0])
    assert not any("height range" in name for name in plan.scene["auto"])
    assert "ssao radius" not in plan.scene["auto"] and "soft_shadows bias" not in plan.scene["auto"]


def test_scene_scale_is_the_horizontal_diagonal_or_the_height() -> None:
    """A footprint's diagonal; a vertical segment's height."""
    assert scene_scale(np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 100.0]])) == 5.0
    assert scene_scale(np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 7.0]])) == 7.0


def test_a_flat_height_range_gets_a_data_note_and_auto_does_not() -> None:
    """Heights 0..1 on a footprint 5e4 units across are flat: noted; auto says nothing."""
    flat = voronoi_pipeline(1e4, {"field": "v", "range": [0, 1]})
    pipeline = Pipeline.model_validate(flat)
    with pytest.warns(DataWarning, match=r"height range 0 \.\. 1 spans .* the heights look flat"):
        prepare_scene(pipeline.scene)
    auto = Pipeline.model_validate(voronoi_pipeline(1e4))
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        prepare_scene(auto.scene)


INVISIBLE = {
    "ssao": ({"type": "ssao", "radius": 1e-4}, r"ssao radius 0.0001 is at most"),
    "depth_of_field": ({"type": "depth_of_field", "coc": 1e-8}, r"depth_of_field blurs by"),
}


@pytest.mark.parametrize("kind", INVISIBLE)
def test_an_invisible_effect_is_warned_about_and_defaults_are_not(kind: str) -> None:
    """A radius under a pixel or a blur under a tenth of one is a warning (what `mfpipe
    render` prints), the same effect at its defaults is not, at 1 and 1e4 scale."""
    effect, message = INVISIBLE[kind]
    pipeline = Pipeline.model_validate(voronoi_pipeline(1.0, effects=[effect]))
    scene = prepare_scene(pipeline.scene)
    with pytest.warns(UserWarning, match=message):
        make_plan(pipeline, scene)
    for scale in (1.0, 1e4):
        default = Pipeline.model_validate(voronoi_pipeline(scale, effects=[{"type": kind}]))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            make_plan(default, prepare_scene(default.scene))


def test_plan_command_prints_extent_layers_and_auto_values(tmp_path, capsys) -> None:
    """`mfpipe plan` lists the world ranges, each layer's triangles, the total and what auto
    resolved to; --json carries the same."""
    path = tmp_path / "p.json"
    path.write_text(json.dumps(voronoi_pipeline(1e4)))
    assert main(["plan", str(path)]) == 0
    out = capsys.readouterr().out
    plan = plan_of(voronoi_pipeline(1e4))
    triangles = plan.scene["layers"][0]["triangles"]
    (x0, x1), (y0, y1) = plan.scene["extent"]["x"], plan.scene["extent"]["y"]
    assert f"scene: x {x0:.6g} .. {x1:.6g}, y {y0:.6g} .. {y1:.6g}, z 0 .. " in out
    assert (x0, x1, y0, y1) == pytest.approx((-2000, 42000, -2000, 32000))
    assert f"layer 1 (voronoi): {triangles} triangles, 6 objects" in out
    assert f"triangles: {triangles + 2} in all (ground included)" in out
    assert f"auto ssao radius: {plan.ssao_radius:.4g}" in out
    assert "auto layer 1 (voronoi) height range: 0 .. " in out
    assert main(["plan", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["scene"]
    assert summary["triangles"] == triangles + 2 and summary["crs"] is None
