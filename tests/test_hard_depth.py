"""Hard cases of depth: far/near ratios up to 1e6, flat cells on the ground, shared faces.

Depth is float32 window depth z_w = (z_ndc + 1) / 2 with LESS (mfpipe.conventions). Two surfaces
a depth distance dd apart at view depth d differ by about near * dd / d^2 in z_w, and z_w has a
step of 2^-24 near 1: a far/near ratio of 1e6 around a scene 10 units away resolves only 0.6
units there. What keeps pictures free of z-fighting is the planner fitting the clip planes to
the scene and prepare keeping the auto ground just under flat cells.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import mfpipe
from mfpipe import backends, prepare
from mfpipe import conventions as cv

from .conftest import boxes_pipeline
from .test_effects import polygon_coverage, window_points

FLAT = {"intensity": 0.0, "ambient": 1.0}
"""Light that shades every pixel with its albedo, so IFs tell faces apart by colour."""
CELL = {"x": 0, "y": 0, "width": 3, "depth": 3, "height": 0.0, "color": "#ff0000"}
"""A zero-height cell lying on the ground (the auto ground is at its z)."""
OUTSIDE = {"eye": [6.0, -5.0, 4.0], "target": [1.5, 1.5, 0.0]}
"""A camera outside the scene's bounds, about 9 units from the cell."""
SIZE = (96, 72)


def cell_interior(renderer: mfpipe.Renderer) -> np.ndarray:
    """Pixels (top row first) whose square and 4 neighbours lie wholly inside the cell's top."""
    corners = np.array([[0, 0, 0], [3, 0, 0], [3, 3, 0], [0, 3, 0]], np.float64)
    full = polygon_coverage(window_points(renderer, corners), *SIZE) == 1.0
    inner = np.zeros_like(full)
    inner[1:-1, 1:-1] = (
        full[1:-1, 1:-1] & full[:-2, 1:-1] & full[2:, 1:-1] & full[1:-1, :-2] & full[1:-1, 2:]
    )
    return inner


def ground_wins(backend: str, camera: dict, frames: int = 16) -> tuple[int, int]:
    """(IF pixels inside the cell that show the ground, interior pixels x frames), AA jitter."""
    pipeline = boxes_pipeline(
        [CELL, {"x": 1.2, "y": 1.2, "width": 0.6, "depth": 0.6, "height": 1.0}],
        scene={"light": FLAT, "ground": {"color": "#00ff00", "margin": 0.3}, "camera": camera},
        effects=[{"type": "antialiasing"}],
        frames=frames,
        output={"size": list(SIZE)},
    )
    wrong = total = 0
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        inner = cell_interior(renderer)
        box = window_points(
            renderer,
            np.array([[x, y, z] for x in (1.2, 1.8) for y in (1.2, 1.8) for z in (0.0, 1.0)]),
        )
        rows = SIZE[1] - 1 - np.arange(SIZE[1])
        cols = np.arange(SIZE[0])
        clear = ~(
            (cols[None, :] >= np.floor(box[:, 0].min()) - 1)
            & (cols[None, :] <= np.ceil(box[:, 0].max()) + 1)
            & (rows[:, None] >= np.floor(box[:, 1].min()) - 1)
            & (rows[:, None] <= np.ceil(box[:, 1].max()) + 1)
        )
        inner &= clear
        for _ in range(frames):
            renderer.step(1)
            albedo = renderer.image("albedo")
            wrong += int(np.sum(inner & (albedo[..., 1] > 0.5)))
            total += int(inner.sum())
    return wrong, total


CAMERAS = {
    "auto": {},
    "low-elevation": {"elevation": 8.0},
    "near-1e-5-far-10": {**OUTSIDE, "near": 1e-5, "far": 10.0},
}


@pytest.mark.parametrize("camera", sorted(CAMERAS))
def test_flat_cells_on_the_ground_never_lose_to_it(backend: str, camera: str) -> None:
    """IF pixels inside a zero-height cell that show the ground instead, over 16 jittered IFs.

    The cell's top and the ground were one plane: their depths tie up to rounding, which
    differs per pixel and per jitter, so the ground won 18 % of the cell's pixel-frames at an
    8 degree elevation (next test; the MF was speckled). prepare now puts the auto ground
    1e-5 of the scene's diagonal (4e-5 here) under the lowest point: under a pixel (0.003 px
    here) and over the depth step of every fitted camera (2^-24 d^2 / near, at most 3e-6
    units here; a ray at elevation e sees the gap as 4e-5 / sin(e) of depth). Bound: 0.
    """
    wrong, total = ground_wins(backend, CAMERAS[camera])
    print(f"{camera}: ground shows through the flat cell in {wrong} of {total} pixel-frames")
    assert total > 1000
    assert wrong == 0


def test_without_the_gap_the_ground_speckles_through(
    backend: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same count with the gap removed: the fix is what the previous test measures."""
    monkeypatch.setattr(prepare, "GROUND_GAP", 0.0)
    wrong, total = ground_wins(backend, CAMERAS["low-elevation"])
    print(f"without the ground gap: the ground wins {wrong} of {total} pixel-frames")
    assert wrong > total // 10


@pytest.mark.parametrize("ratio", [1e4, 1e6])
def test_clip_planes_far_around_the_scene_give_the_fitted_picture(
    backend: str, ratio: float
) -> None:
    """MF difference between given planes (far 100, near 100 / ratio) and fitted ones.

    View depth is linear, so the scene's bounds bound every vertex's depth (the lens and
    sub-pixel offsets move x and y only); planes outside that range clip nothing, and the
    planner moves them onto it. The picture must then be the fitted one bit for bit. The given
    planes used as they are (the naive projection) z-fight: at 1e6 the flat cell loses to the
    ground in over a tenth of its pixels (measured: 53 %; at 1e4: 2 %).
    """
    scene = {"light": FLAT, "ground": {"color": "#00ff00", "margin": 0.3}}
    boxes = [CELL, {"x": 1.2, "y": 1.2, "width": 0.6, "depth": 0.6, "height": 1.0}]

    def pipeline(camera: dict) -> dict:
        return boxes_pipeline(
            boxes,
            scene={**scene, "camera": camera},
            effects=[{"type": "antialiasing"}],
            frames=8,
            output={"size": list(SIZE)},
        )

    fitted = mfpipe.render(pipeline(OUTSIDE), backend=backend)
    given = {**OUTSIDE, "near": 100.0 / ratio, "far": 100.0}
    tightened = mfpipe.render(pipeline(given), backend=backend)
    assert tightened.plan.camera.near == fitted.plan.camera.near
    assert np.array_equal(tightened.image, fitted.image)
    with mfpipe.Renderer(pipeline(given), backend=backend) as renderer:
        inner = cell_interior(renderer)
        camera = renderer.plan.camera
        naive = dataclasses.replace(
            camera, proj=cv.perspective(camera.fov, SIZE[0] / SIZE[1], 100.0 / ratio, 100.0)
        )
        plan = dataclasses.replace(renderer.plan, camera=naive)
        scene_data = renderer.scene
    with backends.create(backend) as raw:
        raw.open(scene_data, plan)
        raw.render(plan.samples.frame(0), plan.dirty(0))
        wrong = int(np.sum(inner & (raw.read("albedo")[..., 1] > 0.5)))
    if ratio >= 1e6:
        assert wrong > inner.sum() // 10, "the naive planes must show what the fit prevents"
    print(
        f"far/near {ratio:g}: fitted {fitted.plan.camera.near:.3g}..{fitted.plan.camera.far:.3g}"
        f"; the given planes as they are: ground wins {wrong} of {int(inner.sum())} pixels"
    )


BLOCK = (
    [
        {"x": 0.0, "y": y, "width": 1.3, "depth": d, "height": 0.7}
        for y, d in ((0.0, 0.37), (0.37, 0.58), (0.95, 0.79), (1.74, 1.0))
    ]
    + [
        {"x": 1.3, "y": y + 0.11, "width": 0.9, "depth": 0.8 * d, "height": 0.7}
        for y, d in ((0.0, 0.37), (0.37, 0.58), (0.95, 0.79), (1.74, 1.0))
    ]
    + [{"x": 0.4, "y": 0.5, "z": 0.7, "width": 0.5, "depth": 0.5, "height": 0.4}]
)
"""Equal-height boxes sharing faces along edges with T-junctions, one box stacked on them."""


def test_shared_and_stacked_faces_show_no_cracks(backend: str) -> None:
    """IF pixels inside the block's top that show the ground, over 32 jittered IFs.

    Adjacent boxes share walls (one of each coplanar pair faces away and is culled), meet
    along collinear edges whose vertices differ (T-junctions), and the stacked box's bottom
    lies on the tops (facing down: culled). Seen from above, only top faces and the stacked
    box's walls can show; the ground can show through only where rasterization leaves a crack.
    Snapped edges of the two sides of a T-junction lie on one line to 1/256 px, and the fill
    rule owns every centre on a shared edge once: bound 0 pixels.
    """
    pipeline = boxes_pipeline(
        [{**b, "color": "#ff0000"} for b in BLOCK],
        scene={
            "light": FLAT,
            "ground": {"color": "#00ff00", "margin": 0.3},
            "camera": {
                "eye": [1.1, 1.35, 9.0],
                "target": [1.1, 1.35, 0.0],
                "up": [0.3, 1.0, 0.0],
                "fov": 30,
            },
        },
        effects=[{"type": "antialiasing"}],
        frames=32,
        output={"size": list(SIZE)},
    )
    with mfpipe.Renderer(pipeline, backend=backend) as renderer:
        full = np.zeros(SIZE[::-1])
        for b in BLOCK[:-1]:
            x0, y0, x1, y1 = b["x"], b["y"], b["x"] + b["width"], b["y"] + b["depth"]
            top = np.array([[x0, y0, 0.7], [x1, y0, 0.7], [x1, y1, 0.7], [x0, y1, 0.7]])
            full += polygon_coverage(window_points(renderer, top), *SIZE)
        inside = np.abs(full - 1.0) < 1e-9
        inner = np.zeros_like(inside)
        inner[1:-1, 1:-1] = (
            inside[1:-1, 1:-1]
            & inside[:-2, 1:-1]
            & inside[2:, 1:-1]
            & inside[1:-1, :-2]
            & inside[1:-1, 2:]
        )
        cracks = 0
        for _ in range(renderer.frames):
            renderer.step(1)
            cracks += int(np.sum(inner & (renderer.image("albedo")[..., 1] > 0.5)))
    print(f"shared faces: {cracks} crack pixels in {int(inner.sum())} x 32 pixel-frames")
    assert inner.sum() > 1000
    assert cracks == 0
