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
from mfpipe.sources import DataWarning
from mfpipe_schemas import Pipeline
from tests.helpers import shading_uniform, warns_if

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
    """The plan of a pipeline dict."""
    pipeline = Pipeline.model_validate(data)
    return make_plan(pipeline, prepare_scene(pipeline.scene))


def test_a_scene_at_scale_1_and_1e4_renders_alike_with_defaults(backend: str) -> None:
    """All four effects and the mapped heights at their defaults: the same cells in metres and
    10^4 times larger give the same picture (the old absolute defaults, 1 m heights and a 1 m
    SSAO radius, flattened the large one). Where a sample lands exactly on an edge the two
    scales' rounding may decide it apart: a camera sample on a cell's edge (the golden-angle
    kernels of seed 0 do so in 3 of the 3072 pixels, by one frame's share of the edge's
    contrast), or SSAO's yes-or-no occlusion of a point (one of m = 8 directions of one frame,
    at most 1/64 of the ambient term). Such pixels stay under 0.5 %, none is off by more than one
    frame's share (1/8), and the mean difference stays under 1e-4."""
    images = [
        mfpipe.render(voronoi_pipeline(scale), backend).image[..., :3] for scale in (1.0, 1e4)
    ]
    difference = np.abs(images[0] - images[1]).max(axis=-1)
    print(f"max {difference.max():.3g}, mean {difference.mean():.3g}")
    assert np.ptp(images[0]) > 0.3  # a picture, not a blank frame
    assert float(np.mean(difference > 1e-4)) <= 0.005
    assert float(difference.max()) <= 1.0 / 8 and float(difference.mean()) < 1e-4


@pytest.mark.parametrize("scale", [1.0, 1e4])
def test_auto_lengths_are_shares_of_the_scene_scale(scale: float) -> None:
    """SSAO radius and bias, the shadow bias (window depth) and the height range follow the
    data's horizontal diagonal."""
    plan = plan_of(voronoi_pipeline(scale))
    diagonal = plan.scene["scale"]
    assert diagonal == pytest.approx(scale * math.hypot(4.4, 3.4))  # the box grown by 5 % of 4
    radius, bias = plan.scene["auto"]["ssao radius"], plan.scene["auto"]["ssao bias"]
    assert radius == pytest.approx(SSAO_RADIUS_SHARE * diagonal)
    assert bias == pytest.approx(SSAO_BIAS_SHARE * radius)
    assert plan.uniforms["ssao"]["radius"].value == float(np.float32(radius))
    assert plan.uniforms["ssao"]["bias"].value == float(np.float32(bias))
    shadow_bias = shading_uniform(plan, "shadow_bias")
    assert shadow_bias == pytest.approx(SHADOW_BIAS_SHARE + SHADOW_ROUNDING)
    low, high = plan.scene["auto"]["layer 0 (voronoi) height range"]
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
    ssao = plan.uniforms["ssao"]
    f32 = np.float32
    assert (ssao["radius"].value, ssao["bias"].value) == (float(f32(0.7)), float(f32(0.02)))
    assert "ssao radius" not in plan.scene["auto"]
    lo, hi = prepare_scene(Pipeline.model_validate(data).scene).bounds
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    assert shading_uniform(plan, "shadow_bias") == 0.15 / (2.0 * radius) + SHADOW_ROUNDING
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
    assert f"layer 0 (voronoi): {triangles} triangles, 6 objects" in out
    assert f"triangles: {triangles + 2} in all (ground included)" in out
    assert f"auto ssao radius: {plan.scene['auto']['ssao radius']:.4g}" in out
    assert "auto layer 0 (voronoi) height range: 0 .. " in out
    assert main(["plan", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["scene"]
    assert summary["triangles"] == triangles + 2 and summary["crs"] is None


LONLAT = {"type": "inline", "x": [10.0, 10.6, 10.2, 10.9, 10.5], "y": [50.0, 50.1, 50.5, 50.6,
          50.3], "fields": {"v": [1.0, 3.0, 2.0, 5.0, 4.0]}, "crs": "EPSG:4326"}  # fmt: skip


def map_pipeline(**camera: object) -> dict:
    """A Voronoi map of five lon/lat points (projected: a map), a wide output."""
    layer = {"type": "voronoi", "points": LONLAT, "height": {"field": "v"}}
    return {
        "scene": {"layers": [layer], "camera": camera},
        "frames": 1,
        "output": {"size": [160, 90]},
    }


def window(plan, points: np.ndarray) -> np.ndarray:
    """(k, 2) window coordinates (x right, y up, pixels) of local points."""
    clip = np.c_[points, np.ones(len(points))] @ (plan.camera.proj @ plan.camera.view).T
    return (clip[:, :2] / clip[:, 3:] + 1.0) / 2.0 * np.array(plan.size, np.float64)


def plate_and_scene(data: dict):
    """The plan and the prepared scene of a pipeline dict, and the ground plate's corners."""
    pipeline = Pipeline.model_validate(data)
    scene = prepare_scene(pipeline.scene)
    plan = make_plan(pipeline, scene)
    lo, hi = scene.bounds
    plate = np.array([[x, y, lo[2]] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    return plan, scene, plate


def test_a_map_is_north_up_with_its_ground_plate_inside_the_image() -> None:
    """Data projected from lon/lat: the auto camera looks north (a point north of the centre
    is drawn above it, one east of it to its right) and all four plate corners are inside."""
    plan, scene, plate = plate_and_scene(map_pipeline())
    assert scene.crs is not None and plan.scene["auto"]["camera frame"] == "ground"
    assert plan.scene["auto"]["camera azimuth"] == -90.0
    width, height = plan.size
    corners = window(plan, plate)
    assert np.all((corners >= 0.0) & (corners <= [width, height]))
    centre = plan.camera.target
    north, south, east = (window(plan, np.array([centre + d]))[0]
                          for d in ([0, 1000.0, 0], [0, -1000.0, 0], [1000.0, 0, 0]))  # fmt: skip
    assert north[1] > south[1] and abs(north[0] - south[0]) < 1e-6 * width
    assert east[0] > window(plan, np.array([centre]))[0][0]
    lon_lo, lat_lo, lon_hi, lat_hi = scene.lonlat_bounds
    assert 9.9 < lon_lo < 10.0 < 10.9 < lon_hi < 11.0 and 49.9 < lat_lo < 50.0 < 50.6 < lat_hi


def test_a_map_framed_by_its_data_alone_lets_the_plate_run_off() -> None:
    """frame: scene (the former framing) puts plate corners outside the image; the data fit."""
    plan, _, plate = plate_and_scene(map_pipeline(frame="scene"))
    corners = window(plan, plate)
    assert not np.all((corners >= 0.0) & (corners <= plan.size))


def test_frame_fill_covers_the_image_with_the_plate() -> None:
    """frame: fill: the rays of the image's corners meet the ground inside the plate, and the
    plate's corners are outside the image."""
    plan, _, plate = plate_and_scene(map_pipeline(frame="fill"))
    eye = plan.camera.eye
    tan_half = math.tan(math.radians(plan.camera.fov) / 2)
    aspect = plan.size[0] / plan.size[1]
    lo, hi = plate.min(axis=0), plate.max(axis=0)
    for sx in (-1, 1):
        for sy in (-1, 1):
            ray = np.array([sx * tan_half * aspect, sy * tan_half, -1.0]) @ plan.camera.view[:3, :3]
            hit = eye + (lo[2] - eye[2]) / ray[2] * ray
            assert np.all(hit[:2] >= lo[:2]) and np.all(hit[:2] <= hi[:2])
    corners = window(plan, plate)
    assert not np.any(np.all((corners >= 0.0) & (corners <= plan.size), axis=1))


def test_frame_fill_that_cannot_cover_the_image_is_a_clear_error() -> None:
    """A corner ray above the horizon can never meet the plate: one line naming the field."""
    data = map_pipeline(frame="fill", elevation=5.0, fov=60.0)
    pipeline = Pipeline.model_validate(data)
    scene = prepare_scene(pipeline.scene)
    with pytest.raises(mfpipe.errors.SceneError, match="frame: fill: the image's corners look"):
        make_plan(pipeline, scene)


def test_a_scene_that_is_not_a_map_keeps_its_three_quarter_view() -> None:
    """No projection: azimuth -55 and the data's box framing, as before."""
    plan = plan_of(voronoi_pipeline(1.0, frames=1))
    assert plan.scene["auto"]["camera azimuth"] == -55.0
    assert plan.scene["auto"]["camera frame"] == "scene"


def test_plan_command_prints_a_maps_projection_and_lonlat_bounds(tmp_path, capsys) -> None:
    """`mfpipe plan` of a map names its CRS and its lon/lat bounds."""
    path = tmp_path / "map.json"
    path.write_text(json.dumps(map_pipeline()))
    assert main(["plan", str(path)]) == 0
    out = capsys.readouterr().out
    assert "  projection: +proj=laea" in out
    assert "  lon/lat: 9.9" in out and " E, 49.9" in out


@pytest.mark.gl
def test_render_prints_the_invisible_effect_warning(tmp_path, capsys) -> None:
    """`mfpipe render` shows the warning as one line on stderr."""
    data = voronoi_pipeline(1.0, effects=[{"type": "ssao", "radius": 1e-4}], frames=1)
    data["output"] = {"size": [32, 24], "path": str(tmp_path / "out.png")}
    path = tmp_path / "p.json"
    path.write_text(json.dumps(data))
    assert main(["render", "-q", str(path)]) == 0
    assert "mfpipe: warning: ssao radius 0.0001 is at most" in capsys.readouterr().err


def test_extrude_and_treemap_heights_are_auto_shares_of_their_footprint(tmp_path) -> None:
    """The auto range is 0 .. 10 % of each layer's footprint diagonal: an extruded lon/lat
    square (projected, metres) and a treemap's leaves, the largest value at the top."""
    square = [[[10.0, 50.0], [10.1, 50.0], [10.1, 50.1], [10.0, 50.1], [10.0, 50.0]]]
    features = [
        {
            "type": "Feature",
            "properties": {"v": v},
            "geometry": {"type": "Polygon", "coordinates": square},
        }
        for v in (1.0, 3.0)
    ]
    (tmp_path / "d.geojson").write_text(
        json.dumps({"type": "FeatureCollection", "features": features})
    )
    tree = {"name": "root", "children": [{"name": "a", "v": 1.0}, {"name": "b", "v": 4.0}]}
    (tmp_path / "t.json").write_text(json.dumps(tree))
    layers = [
        {"type": "extrude", "path": str(tmp_path / "d.geojson"), "height": {"field": "v"}},
        {
            "type": "treemap",
            "source": {"type": "json", "path": str(tmp_path / "t.json")},
            "area": None,
            "height": {"field": "v"},
            "level_height": 0.0,
            "size": [300.0, 400.0],
        },
    ]
    for layer in layers:
        pipeline = Pipeline.model_validate({"scene": {"layers": [layer]}})
        with warnings.catch_warnings():
            warnings.simplefilter("error", DataWarning)
            scene = prepare_scene(pipeline.scene)
        (extent,) = scene.layers
        footprint = math.hypot(*(extent.bounds[1, :2] - extent.bounds[0, :2]))
        assert extent.height_range == pytest.approx((0.0, HEIGHT_SHARE * footprint))
        assert extent.bounds[1, 2] == pytest.approx(HEIGHT_SHARE * footprint)
    assert footprint == pytest.approx(500.0, rel=0.01)  # the 300 x 400 map, less padding


@pytest.mark.parametrize(
    ("lons", "west", "east"),
    [
        ([170, 175, 179, -179, -175, -170], (166, 170), (-170, -166)),  # across ±180°
        ([-170, -90, 0, 90, 170, 175, -175], (-180, -180), (180, 180)),  # the world
    ],
)
def test_a_maps_lonlat_bounds_leave_out_the_widest_gap(lons, west, east) -> None:
    """Data across ±180° read west > east (not -179 .. 179); world data -180 .. 180."""
    lats = [50.0 + k for k in range(len(lons))]
    points = {"type": "inline", "x": lons, "y": lats, "crs": "EPSG:4326"}
    pipeline = Pipeline.model_validate(
        {"scene": {"layers": [{"type": "voronoi", "points": points}]}}
    )
    world = west == (-180, -180)  # one azimuthal projection of the world distorts it
    with warns_if(world, "distorts shapes by up to", DataWarning):
        got_west, south, got_east, north = prepare_scene(pipeline.scene).lonlat_bounds
    assert west[0] <= got_west <= west[1] and east[0] <= got_east <= east[1]
    assert south < 50.0 and north > lats[-1]
