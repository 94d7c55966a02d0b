"""Every backend gives the pictures of a reference backend (mfpipe.compare and raw buffers).

The reference is the backend named by MFPIPE_REFERENCE_BACKEND, else the first backend under
test (MFPIPE_TEST_BACKENDS order, else registry order); every other backend under test is
compared with it, within bounds chosen by the capabilities both declare (`Backend.capabilities`),
never by name. Where a second backend cannot start, or there is none, these tests fail under CI
and skip on a developer's machine, naming why.

The default bounds are the measured agreement of moderngl and warp with a margin for other Mesa
versions. Measured on llvmpipe (Mesa 22.3) against warp-cpu at 128x96 on the small scene, for
each effect alone and all together and in every accumulation format: coverage, depth, normals,
AO, the shadow map and every IF and MF identical, bit for bit. At 1280x720 (6 693 boxes, all
effects) a few pixels per IF (about 2e-6 of them) still take the other side of a shadow-test
tie: GL's shader compiler reorders the sums of q = L [P, 1] in a way the warp kernel follows
only mostly.
"""

from __future__ import annotations

import dataclasses
import os
from typing import NamedTuple

import numpy as np
import pytest

import mfpipe
from mfpipe.compare import compare
from tests.helpers import (
    BAD_GEOMETRY,
    LOW,
    TOP,
    backend_class,
    backends_under_test,
    disc_fan,
    quad_grid,
    render_soup,
    require_available,
    unavailable,
    warns_if,
)

pytestmark = [pytest.mark.gl, pytest.mark.warp]  # the reference backend and a candidate

SIZE = [128, 96]
FRAMES = 32
EFFECTS = {
    "antialiasing": {"type": "antialiasing"},
    "depth_of_field": {"type": "depth_of_field", "coc": 0.02},
    "ssao": {"type": "ssao", "radius": 0.5},
    "soft_shadows": {"type": "soft_shadows", "map_size": 1024},
    "fog": {"type": "fog"},
}
STACKS = {**{name: [effect] for name, effect in EFFECTS.items()}, "all": list(EFFECTS.values())}
STILL = {"fog"}
"""Stacks that vary nothing per frame: they plan one frame."""


@dataclasses.dataclass(frozen=True)
class Tolerance:
    """How far a backend may be from the reference."""

    edge_share: float
    """Largest share of pixels whose coverage may differ in one IF."""
    depth: float
    """Largest window-depth difference where both cover a pixel."""
    mf_max_abs: float
    """Largest channel difference of the 32-frame MF."""
    mf_mean_abs: float
    """Largest mean channel difference of the 32-frame MF."""
    mf_share: float
    """Largest share of MF pixels more than the pipeline's agreement.pixel (0.02) apart."""

    def tightest(self, other: Tolerance) -> Tolerance:
        """Each bound the smaller of the two."""
        return Tolerance(
            *(
                min(a, b)
                for a, b in zip(dataclasses.astuple(self), dataclasses.astuple(other), strict=True)
            )
        )


DOCUMENTED = Tolerance(
    edge_share=0.002, depth=1e-6, mf_max_abs=1e-4, mf_mean_abs=1e-6, mf_share=0.001
)
"""Bounds for any two backends that follow mfpipe.conventions (measured for moderngl vs warp:
0 for each)."""
BY_CAPABILITY = {
    "exact_raster": dataclasses.replace(DOCUMENTED, edge_share=0.0, depth=0.0),
}
"""Tighter bounds where both backends declare a capability: "exact_raster" (coverage and
window depth computed bit for bit as mfpipe.conventions says) leaves no room for edges or
depth."""


def tolerance(capabilities: frozenset[str]) -> Tolerance:
    """The bounds for a pair of backends that both declare `capabilities`."""
    bounds = DOCUMENTED
    for capability in sorted(capabilities & BY_CAPABILITY.keys()):
        bounds = bounds.tightest(BY_CAPABILITY[capability])
    return bounds


BACKENDS = backends_under_test()
REFERENCE = os.environ.get("MFPIPE_REFERENCE_BACKEND") or (BACKENDS[0] if BACKENDS else None)
CANDIDATES = [name for name in BACKENDS if name != REFERENCE]


class Pair(NamedTuple):
    """The reference backend, a backend compared with it, and the bounds between them."""

    reference: str
    candidate: str
    capabilities: frozenset[str]
    """What both declare."""
    tolerance: Tolerance

    @property
    def names(self) -> tuple[str, str]:
        return self.reference, self.candidate


@pytest.fixture(params=CANDIDATES or [None], ids=lambda name: name or "no-second-backend")
def pair(request: pytest.FixtureRequest) -> Pair:
    """The reference and one other backend, both able to start (a failure under CI, a skip
    elsewhere, naming why not)."""
    if request.param is None:
        unavailable(
            f"agreement needs a second backend besides the reference {REFERENCE}; "
            f"backends under test: {BACKENDS}"
        )
    require_available(REFERENCE, request.param)
    shared = backend_class(REFERENCE).capabilities & backend_class(request.param).capabilities
    return Pair(REFERENCE, request.param, shared, tolerance(shared))


def require_shared(pair: Pair, *capabilities: str) -> None:
    """Skip unless both backends of the pair declare the capabilities."""
    missing = set(capabilities) - pair.capabilities
    if missing:
        pytest.skip(f"{' and '.join(pair.names)} do not both declare {sorted(missing)}")


def stack_pipeline(small_pipeline: dict, stack: str, **extra: object) -> dict:
    """The small scene with one effect stack, 128x96, 32 frames."""
    return {
        **small_pipeline,
        "effects": STACKS[stack],
        "frames": FRAMES,
        "output": {"size": SIZE},
        **extra,
    }


def first_frame(pipeline: dict, backend: str) -> dict[str, np.ndarray]:
    """Depth, normal and the IF of frame 0 on one backend."""
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        renderer.step(1)
        return {what: renderer.image(what) for what in ("depth", "normal", "frame")}


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_single_frame_coverage_depth_and_normals_agree(
    pair: Pair, small_pipeline: dict, stack: str
) -> None:
    """IF 0: the same pixels covered (but for a few edge pixels), the same depth and normals."""
    pipeline = stack_pipeline(small_pipeline, stack)
    with warns_if(stack in STILL, "nothing varies per frame: planning n = 1"):
        a, b = (first_frame(pipeline, name) for name in pair.names)
    covered_a, covered_b = a["depth"] > 0.0, b["depth"] > 0.0
    assert np.mean(covered_a != covered_b) <= pair.tolerance.edge_share
    common = covered_a & covered_b
    assert np.abs(a["depth"] - b["depth"])[common].max() <= pair.tolerance.depth
    assert np.array_equal(a["normal"][common], b["normal"][common])


@pytest.mark.parametrize("stack", sorted(STACKS))
def test_multi_frame_agrees(pair: Pair, small_pipeline: dict, stack: str) -> None:
    """The 32-frame MF of each effect stack agrees within the documented bounds."""
    pipeline = stack_pipeline(small_pipeline, stack)
    with warns_if(stack in STILL, "nothing varies per frame: planning n = 1"):
        result = compare(pipeline, pair.names, checkpoints=(1, None))
    final = result.final[0]
    assert final.frames == (1 if stack in STILL else FRAMES)
    assert final.max_abs <= pair.tolerance.mf_max_abs, result.table()
    assert final.mean_abs <= pair.tolerance.mf_mean_abs, result.table()
    assert final.share_over <= pair.tolerance.mf_share, result.table()
    assert result.passed


@pytest.mark.parametrize(
    "accumulation",
    [
        {"format": "rgba8"},
        {"format": "rgba8", "rounding": "stochastic", "seed": 3},
        {"format": "rgba16f"},
    ],
)
def test_accumulation_formats_agree(pair: Pair, small_pipeline: dict, accumulation: dict) -> None:
    """Rounding into 8-bit (nearest, stochastic) and half floats is the same on both, to one
    step of the format where an ulp of difference before rounding would cross a step
    (measured: identical). Run where both declare the format (and stochastic rounding)."""
    require_shared(
        pair,
        accumulation["format"],
        *(["stochastic"] if accumulation.get("rounding") == "stochastic" else []),
    )
    pipeline = stack_pipeline(small_pipeline, "all", accumulation=accumulation)
    final = compare(pipeline, pair.names, checkpoints=(None,)).final[0]
    step = 1.0 / 255.0 if accumulation["format"] == "rgba8" else 2.0**-10
    assert final.max_abs <= step * 1.0001 and final.share_over <= pair.tolerance.mf_share
    assert final.mean_abs <= pair.tolerance.mf_mean_abs * 10


SOUPS = {
    **{name: (tris, LOW) for name, tris in BAD_GEOMETRY.items()},
    "disc fan": (disc_fan(), TOP),
    "quad grid": (quad_grid(), TOP),
}


@pytest.mark.parametrize("name", sorted(SOUPS))
def test_bad_geometry_agrees(pair: Pair, name: str) -> None:
    """Clipped, behind-the-eye and shared-edge geometry: identical coverage and depth."""
    triangles, camera = SOUPS[name]
    a, b = (render_soup(backend, triangles, camera) for backend in pair.names)
    assert np.mean((a["depth"] > 0.0) != (b["depth"] > 0.0)) <= pair.tolerance.edge_share
    assert np.abs(a["depth"] - b["depth"]).max() <= pair.tolerance.depth
    assert np.array_equal(a["normal"], b["normal"])


def test_random_triangles_around_the_eye_agree(pair: Pair) -> None:
    """Many random triangles in, behind and beside the view: the same winners, same depth."""
    rng = np.random.default_rng(11)
    corners = rng.uniform([-6.0, -4.0, -1.0], [6.0, 14.0, 4.0], (300, 1, 3))
    triangles = corners + rng.normal(0.0, 1.5, (300, 3, 3))
    with pytest.warns(UserWarning, match="may cut geometry in view"):  # the eye is among them
        a, b = (render_soup(backend, triangles, LOW) for backend in pair.names)
    assert np.mean((a["depth"] > 0.0) != (b["depth"] > 0.0)) <= pair.tolerance.edge_share
    assert np.abs(a["depth"] - b["depth"]).max() <= pair.tolerance.depth
    assert np.mean(np.any(a["albedo"] != b["albedo"], axis=-1)) <= pair.tolerance.edge_share


def test_compare_reports_and_writes_heat_map(pair: Pair, small_pipeline: dict, tmp_path) -> None:
    """compare(): every checkpoint per pair, a text table, report.json and a heat map PNG."""
    import json

    import OpenImageIO as oiio

    pipeline = {**small_pipeline, "effects": STACKS["all"], "frames": 8}
    result = compare(pipeline, pair.names)
    assert [m.frames for m in result.pairs] == [1, 4, 8]
    assert f"{pair.reference} vs {pair.candidate}" in result.table()
    assert "agree" in result.table()
    paths = result.write(tmp_path / "out")
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert report["all_passed"] is True and len(report["pairs"]) == 3
    heat = oiio.ImageBuf(str(tmp_path / "out" / f"diff_{pair.reference}_{pair.candidate}.png"))
    assert heat.spec().width == small_pipeline["output"]["size"][0]
    assert len(paths) == 2


def test_a_smooth_mesh_agrees(pair: Pair, tmp_path) -> None:
    """A smooth-shaded torus with every effect: IF 0's interpolated normals agree to 1e-6 (a
    shader compiler may fuse their sums; on llvmpipe against warp-cpu they are identical bit
    for bit), and the 32-frame MF agrees within the bounds of the boxes."""
    import trimesh

    path = tmp_path / "torus.ply"
    trimesh.creation.torus(1.0, 0.4, major_sections=32, minor_sections=16).export(path)
    layer = {"type": "mesh", "path": str(path), "shading": "smooth"}
    pipeline = {"scene": {"layers": [layer]}, "effects": STACKS["all"], "frames": FRAMES,
                "output": {"size": SIZE}}  # fmt: skip
    a, b = (first_frame(pipeline, name) for name in pair.names)
    common = (a["depth"] > 0.0) & (b["depth"] > 0.0)
    assert np.abs(a["normal"] - b["normal"])[common].max() <= 1e-6
    result = compare(pipeline, pair.names, checkpoints=(1, None))
    final = result.final[0]
    assert final.max_abs <= pair.tolerance.mf_max_abs, result.table()
    assert final.share_over <= pair.tolerance.mf_share, result.table()
    assert result.passed
