"""The moderngl and the warp backend give the same pictures (mfpipe.compare and raw buffers).

Both backends are needed: where one cannot start, these tests fail under CI and skip on a
developer's machine. Bounds are the measured agreement with a margin for other Mesa versions.
Measured on llvmpipe (Mesa 22.3) against warp-cpu at 128x96 on the small scene, for each effect
alone and all together and in every accumulation format: coverage, depth, normals, AO, the
shadow map and every IF and MF identical, bit for bit. At 1280x720 (6 693 boxes, all effects)
a few pixels per IF (about 2e-6 of them) still take the other side of a shadow-test tie: GL's
shader compiler reorders the sums of q = L [P, 1] in a way the warp kernel follows only mostly.
"""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest

import mfpipe
from mfpipe import backends
from mfpipe.compare import compare
from tests.test_warp_raster import BAD_GEOMETRY, LOW, TOP, disc_fan, quad_grid, render_soup

PAIR = ("moderngl", "warp")
SIZE = [128, 96]
FRAMES = 32
EFFECTS = {
    "antialiasing": {"type": "antialiasing"},
    "depth_of_field": {"type": "depth_of_field", "coc": 0.02},
    "ssao": {"type": "ssao", "radius": 0.5},
    "soft_shadows": {"type": "soft_shadows", "map_size": 1024},
}
STACKS = {**{name: [effect] for name, effect in EFFECTS.items()}, "all": list(EFFECTS.values())}

EDGE_SHARE = 0.002
"""Largest share of pixels whose coverage may differ in one IF (measured: 0)."""
DEPTH_TOLERANCE = 1e-6
"""Largest window-depth difference where both cover a pixel (measured: 0)."""
MF_MAX_ABS = 1e-4
"""Largest channel difference of the 32-frame MF (measured: 0)."""
MF_MEAN_ABS = 1e-6
"""Largest mean channel difference of the 32-frame MF (measured: 0)."""
MF_SHARE = 0.001
"""Largest share of MF pixels more than 0.02 apart (measured: 0)."""


@pytest.fixture
def both() -> tuple[str, str]:
    """Both backends, or a failure under CI (a skip elsewhere) naming the missing one."""
    missing = [s for s in backends.status(list(PAIR)) if not s.available]
    if missing:
        message = "; ".join(f"backend {s.name} unavailable: {s.reason}" for s in missing)
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return PAIR


def stack_pipeline(small_pipeline: dict, stack: str, **extra: object) -> dict:
    """The small scene with one effect stack, 128x96, 32 frames."""
    return {**small_pipeline, "effects": STACKS[stack], "frames": FRAMES,
            "output": {"size": SIZE}, **extra}


def first_frame(pipeline: dict, backend: str) -> dict[str, np.ndarray]:
    """Depth, normal and the IF of frame 0 on one backend."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        renderer = mfpipe.Renderer(pipeline, backend=backend)
    with renderer:
        renderer.step(1)
        return {what: renderer.image(what) for what in ("depth", "normal", "frame")}


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_single_frame_coverage_depth_and_normals_agree(
    both: tuple[str, str], small_pipeline: dict, stack: str
) -> None:
    """IF 0: the same pixels covered (but for a few edge pixels), the same depth and normals."""
    pipeline = stack_pipeline(small_pipeline, stack)
    a, b = (first_frame(pipeline, name) for name in both)
    covered_a, covered_b = a["depth"] > 0.0, b["depth"] > 0.0
    assert np.mean(covered_a != covered_b) <= EDGE_SHARE
    common = covered_a & covered_b
    assert np.abs(a["depth"] - b["depth"])[common].max() <= DEPTH_TOLERANCE
    assert np.array_equal(a["normal"][common], b["normal"][common])


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_multi_frame_agrees(both: tuple[str, str], small_pipeline: dict, stack: str) -> None:
    """The 32-frame MF of each effect stack agrees within the documented bounds."""
    result = compare(stack_pipeline(small_pipeline, stack), both, checkpoints=(1, None))
    final = result.final[0]
    assert final.frames == FRAMES
    assert final.max_abs <= MF_MAX_ABS, result.table()
    assert final.mean_abs <= MF_MEAN_ABS, result.table()
    assert final.share_over <= MF_SHARE, result.table()
    assert result.passed


@pytest.mark.parametrize("accumulation", [
    {"format": "rgba8"}, {"format": "rgba8", "rounding": "stochastic", "seed": 3},
    {"format": "rgba16f"},
])
def test_accumulation_formats_agree(
    both: tuple[str, str], small_pipeline: dict, accumulation: dict
) -> None:
    """Rounding into 8-bit (nearest, stochastic) and half floats is the same on both, to one
    step of the format where an ulp of difference before rounding would cross a step
    (measured: identical)."""
    pipeline = stack_pipeline(small_pipeline, "all", accumulation=accumulation)
    final = compare(pipeline, both, checkpoints=(None,)).final[0]
    step = 1.0 / 255.0 if accumulation["format"] == "rgba8" else 2.0**-10
    assert final.max_abs <= step * 1.0001 and final.share_over <= MF_SHARE
    assert final.mean_abs <= MF_MEAN_ABS * 10


SOUPS = {
    **{name: (tris, LOW) for name, tris in BAD_GEOMETRY.items()},
    "disc fan": (disc_fan(), TOP),
    "quad grid": (quad_grid(), TOP),
}


@pytest.mark.parametrize("name", sorted(SOUPS))
def test_bad_geometry_agrees(both: tuple[str, str], name: str) -> None:
    """Clipped, behind-the-eye and shared-edge geometry: identical coverage and depth."""
    triangles, camera = SOUPS[name]
    a, b = (render_soup(backend, triangles, camera) for backend in both)
    assert np.mean((a["depth"] > 0.0) != (b["depth"] > 0.0)) <= EDGE_SHARE
    assert np.abs(a["depth"] - b["depth"]).max() <= DEPTH_TOLERANCE
    assert np.array_equal(a["normal"], b["normal"])


def test_random_triangles_around_the_eye_agree(both: tuple[str, str]) -> None:
    """Many random triangles in, behind and beside the view: the same winners, same depth."""
    rng = np.random.default_rng(11)
    corners = rng.uniform([-6.0, -4.0, -1.0], [6.0, 14.0, 4.0], (300, 1, 3))
    triangles = corners + rng.normal(0.0, 1.5, (300, 3, 3))
    a, b = (render_soup(backend, triangles, LOW) for backend in both)
    assert np.mean((a["depth"] > 0.0) != (b["depth"] > 0.0)) <= EDGE_SHARE
    assert np.abs(a["depth"] - b["depth"]).max() <= DEPTH_TOLERANCE
    assert np.mean(np.any(a["albedo"] != b["albedo"], axis=-1)) <= EDGE_SHARE


def test_compare_reports_and_writes_heat_map(
    both: tuple[str, str], small_pipeline: dict, tmp_path
) -> None:
    """compare(): every checkpoint per pair, a text table, report.json and a heat map PNG."""
    import json

    import OpenImageIO as oiio

    pipeline = {**small_pipeline, "effects": STACKS["all"], "frames": 8}
    result = compare(pipeline, both)
    assert [m.frames for m in result.pairs] == [1, 4, 8]
    assert "moderngl vs warp" in result.table() and "agree" in result.table()
    paths = result.write(tmp_path / "out")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["all_passed"] is True and len(report["pairs"]) == 3
    heat = oiio.ImageBuf(str(tmp_path / "out" / "diff_moderngl_warp.png"))
    assert heat.spec().width == small_pipeline["output"]["size"][0]
    assert len(paths) == 2
