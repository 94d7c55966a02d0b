"""Fog (depth cueing): its formula, its plan (a colour term, none when absent or disabled), both
backends against the ray tracer, and the look over the city (far blocks fade to the sky)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import mfpipe
from mfpipe import raytrace
from mfpipe.camera import camera_setup
from mfpipe.effects import Context, fog
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from tests.helpers import boxes_pipeline

ROOT = Path(__file__).parents[2]
BOXES = [
    {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2, "color": "#ffffff"},
    {"x": 3, "y": 4, "width": 1, "depth": 1, "height": 1, "color": "#d95f02"},
]
FLAT = {"ambient": 1.0, "intensity": 0.0}
"""Light that shades every face with its albedo, so the image is the fog's blend alone."""


def pipeline_of(*stack: dict, **scene: object) -> mfpipe.Pipeline:
    """The boxes on a ground plane with the stack, 96x72, one frame."""
    data = boxes_pipeline(
        BOXES,
        effects=list(stack),
        output={"size": [96, 72]},
        scene={"light": FLAT, "background": "#8899aa", **scene},
    )
    return mfpipe.load(data)


def plan_of(pipeline: mfpipe.Pipeline):
    return make_plan(pipeline, prepare_scene(pipeline.scene))


def test_factor_keeps_the_colour_before_start_and_falls_exponentially_beyond() -> None:
    """f = 1 up to start, exp(-density (d - start)) beyond."""
    f = fog.factor(np.array([0.0, 2.0, 3.0, 2.0 + math.log(2) / 0.5]), 2.0, 0.5)
    assert f.tolist() == pytest.approx([1.0, 1.0, math.exp(-0.5), 0.5])


def test_the_plan_holds_a_colour_term_only_with_fog_enabled() -> None:
    """Without fog (absent or disabled) no term; with it a colour term reading no buffer, with
    the eye, the background as colour by default, and the auto start and density listed."""
    assert not any(t.effect == "fog" for t in plan_of(pipeline_of()).terms)
    assert not plan_of(pipeline_of({"type": "fog", "enabled": False})).terms
    plan = plan_of(pipeline_of({"type": "fog"}))
    (term,) = plan.terms
    assert (term.effect, term.slot, term.reads, term.frame) == ("fog", "colour", (), ())
    assert np.allclose(term.uniforms["fog_colour"].value, plan.background)
    start, density = plan.scene["auto"]["fog start"], plan.scene["auto"]["fog density"]
    assert term.uniforms["fog_start"].value == start and start > 0
    assert term.uniforms["fog_density"].value == density
    given = plan_of(pipeline_of({"type": "fog", "start": 1, "density": 0.2, "color": "#ff0000"}))
    (term,) = given.terms
    assert term.uniforms["fog_colour"].value == (1.0, 0.0, 0.0)
    assert (term.uniforms["fog_start"].value, term.uniforms["fog_density"].value) == (1.0, 0.2)
    assert "fog start" not in given.scene["auto"]
    assert plan.varying == frozenset() and plan.frames == 1


def test_auto_density_leaves_the_farthest_view_depth_half_fog() -> None:
    """f at the farthest view depth of the scene's bounds is 1 - FAR_SHARE with density auto."""
    pipeline = pipeline_of({"type": "fog"})
    scene = prepare_scene(pipeline.scene)
    ctx = Context(pipeline, scene, 1, frozenset(), camera_setup(pipeline, scene))
    start, density = fog.start_and_density(pipeline.effects[0], ctx)
    assert (start, fog.factor(ctx.view_depths()[1], start, density)) == pytest.approx(
        (ctx.view_depths()[0], 1.0 - fog.FAR_SHARE)
    )


@pytest.mark.warp  # the ray tracer
def test_fog_on_each_backend_matches_the_ray_tracer(backend: str) -> None:
    """Pixel centres, flat light: the rasterized fog image equals the ray-traced one within
    float32 and the table's interpolation on all but the pixels of silhouettes (where a centre
    can land on either side in the two), and fog moves the image by far more than that."""
    pipeline = pipeline_of({"type": "fog", "density": 0.15, "start": 2.0})
    image = mfpipe.render(pipeline, backend).image
    traced = raytrace.render(pipeline, raytrace.Settings(rays=1)).image
    plain = raytrace.render(pipeline_of(), raytrace.Settings(rays=1)).image
    miss = np.abs(image - traced).max(axis=-1)
    print(f"fog vs ray tracer: {np.mean(miss > 1e-4):.2%} of pixels over 1e-4")
    assert np.mean(miss > 1e-4) < 0.02
    assert np.quantile(miss, 0.9) < 1e-5
    assert np.abs(traced - plain).max() > 0.2


def test_fog_fades_the_far_city_towards_the_sky(backend: str) -> None:
    """Over the built-in city, fog blends the far blocks (top of the image) towards the
    background more than the near ones: the colour's distance to the sky shrinks the more,
    the farther the row."""
    base = mfpipe.load(ROOT / "examples" / "foggy_city.yaml").model_dump()
    base["effects"] = [e for e in base["effects"] if e["type"] == "fog"]
    without = {**base, "effects": []}
    images = [mfpipe.render(d, backend, frames=1, size=(160, 90)).image for d in (without, base)]
    sky = np.asarray(prepare_scene(mfpipe.load(base).scene).background)
    near_sky = [np.abs(im[..., :3] - sky).sum(axis=-1) for im in images]
    covered = images[0][..., :3].sum(axis=-1) != images[1][..., :3].sum(axis=-1)
    kept = np.where(covered, near_sky[1] / np.maximum(near_sky[0], 1e-6), np.nan)
    far, near = np.nanmedian(kept[20:35]), np.nanmedian(kept[65:80])
    assert 0.0 < far < near < 1.0
