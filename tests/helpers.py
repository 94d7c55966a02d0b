"""Helpers the test files share: pipelines, geometry, triangle soups, the backend registry.

Fixtures live in conftest.py; everything a test calls directly lives here, so no test file
imports from another.
"""

from __future__ import annotations

import contextlib
import math
import os
import socket
import threading
from typing import Any

import numpy as np
import pytest

from mfpipe import plugins
from mfpipe.contract import Plan, PreparedScene
from mfpipe.plan import make_plan, resolvable_frames
from mfpipe.plugins.driver import Backend
from mfpipe.prepare import face_normals
from mfpipe_schemas import Pipeline

# --- backends ------------------------------------------------------------------------------


def backends_under_test() -> list[str]:
    """The backends under test: MFPIPE_TEST_BACKENDS (comma-separated, in that order), else
    every registered backend in registry order."""
    chosen = os.environ.get("MFPIPE_TEST_BACKENDS")
    if chosen:
        return [name.strip() for name in chosen.split(",") if name.strip()]
    return [s.name for s in plugins.status()]


def require_available(*names: str) -> None:
    """Fail under CI (CI=true), skip elsewhere, naming each of the backends that cannot start."""
    missing = [s for s in plugins.status(list(names)) if not s.available]
    if missing:
        unavailable(
            "; ".join(f"backend {s.name} unavailable: {s.reason}" for s in missing))


def unavailable(message: str) -> None:
    """Report a backend the test needs and cannot have: a failure under CI, else a skip."""
    if os.environ.get("CI"):
        pytest.fail(message)
    pytest.skip(message)


def backend_class(name: str) -> type[Backend]:
    """The class a registered backend name (optionally 'name:device') resolves to, loaded
    through the registry without creating or opening anything."""
    registered = plugins._registered()
    base, _ = plugins.parse_spec(name)
    if base not in registered:
        raise LookupError(f"backend {base!r} is not registered ({', '.join(sorted(registered))})")
    return registered[base].load()


def shading_uniform(plan: Plan, name: str) -> float:
    """The value of a uniform of one of the plan's shading terms."""
    (value,) = [t.uniforms[name].value for t in plan.terms if name in t.uniforms]
    return value


# --- pipelines -----------------------------------------------------------------------------


TWO_BOXES = [
    {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2, "color": "#d95f02"},
    {"x": 1.5, "y": 0.2, "width": 1, "depth": 1.5, "height": 1, "color": "#1b9e77"},
]
"""A tall and a low box side by side: edges, a shadow on the ground and between them, and a
corner for SSAO, in few pixels (the usual small scene of the backend tests)."""


def boxes_pipeline(boxes: list[dict], **top: object) -> dict:
    """A pipeline dict of the given boxes, small output, no effects unless given."""
    pipeline: dict = {
        "scene": {"layers": [{"type": "boxes", "boxes": boxes}]},
        "output": {"size": [64, 48]},
        "frames": 1,
    }
    for key, value in top.items():
        if key == "scene":
            pipeline["scene"].update(value)  # type: ignore[arg-type]
        else:
            pipeline[key] = value
    return pipeline


# --- geometry ------------------------------------------------------------------------------


def pixel_rays(camera, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """The eye (3,) and the (H, W, 3) directions of the pixel centres' unjittered rays, top
    row first (float64, local frame; directions of unit view depth, not unit length)."""
    width, height = size
    tan_half = np.tan(np.radians(camera.fov) / 2)
    xs = ((np.arange(width) + 0.5) / width * 2 - 1) * tan_half * width / height
    ys = ((np.arange(height) + 0.5) / height * 2 - 1) * tan_half
    dx, dy = np.meshgrid(xs, ys[::-1])
    rotation, translation = camera.view[:3, :3], camera.view[:3, 3]
    eye = -rotation.T @ translation
    return eye, np.stack([dx, dy, -np.ones_like(dx)], axis=-1) @ rotation


def ground_hits(camera, size: tuple[int, int], ground_z: float) -> np.ndarray:
    """(H, W, 3) local points where the pixel centres' unjittered rays meet the plane z =
    ground_z, top row first (a float64 ray cast to check rendered pixels against)."""
    eye, direction = pixel_rays(camera, size)
    return eye + ((ground_z - eye[2]) / direction[..., 2])[..., None] * direction


def box_entries(
    start: np.ndarray, direction: np.ndarray, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Slab test of rays against the box [lo, hi] (float64): the entry and exit distances and
    the axis of the entry face, per ray (a ray misses where exit < max(entry, 0))."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (lo - start) / direction, (hi - start) / direction
        low = np.where(np.isnan(t0), -np.inf, np.minimum(t0, t1))
        high = np.where(np.isnan(t0), np.inf, np.maximum(t0, t1))
    return low.max(axis=-1), high.min(axis=-1), low.argmax(axis=-1)


def box_occluded(points: np.ndarray, light: np.ndarray, boxes: list[tuple]) -> np.ndarray:
    """Whether the ray from each point towards the light hits one of the (lo, hi) boxes."""
    hit = np.zeros(points.shape[:-1], bool)
    for lo, hi in boxes:
        entry, leave, _ = box_entries(points, light, lo, hi)
        hit |= leave >= np.maximum(entry, 0.0)
    return hit


def first_box_hits(
    start: np.ndarray, direction: np.ndarray, boxes: list[tuple], ground_z: float
) -> tuple[np.ndarray, np.ndarray]:
    """The nearest points where rays meet the (lo, hi) boxes or the plane z = ground_z, and
    the outward unit normals there (float64; NaN where a ray meets nothing)."""
    shape = direction.shape
    nearest = np.full(shape[:-1], np.inf)
    normal = np.full(shape, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        ground = (ground_z - start[..., 2]) / direction[..., 2]
    hit = ground > 0.0
    nearest[hit] = ground[hit]
    normal[hit] = (0.0, 0.0, 1.0)
    for lo, hi in boxes:
        entry, leave, axis = box_entries(start, direction, lo, hi)
        closer = (leave >= entry) & (entry > 0.0) & (entry < nearest)
        nearest[closer] = entry[closer]
        face = np.zeros(shape)
        np.put_along_axis(face, axis[..., None], 1.0, axis=-1)
        sign = -np.sign(np.take_along_axis(direction, axis[..., None], axis=-1))
        normal[closer] = (face * sign)[closer]
    points = start + np.where(np.isfinite(nearest), nearest, np.nan)[..., None] * direction
    return points, normal


def window_points(renderer, points: np.ndarray) -> np.ndarray:
    """(k, 2) window coordinates (x, y up, pixels) of world points, in float64, no offsets
    (renderer: an open mfpipe.Renderer)."""
    plan = renderer.plan
    local = np.asarray(points, np.float64) - renderer.scene.origin
    clip = (plan.camera.proj @ plan.camera.view @ np.c_[local, np.ones(len(local))].T).T
    ndc = clip[:, :2] / clip[:, 3:]
    return (ndc + 1.0) / 2.0 * np.array(plan.size, np.float64)


def pixel_indices(renderer, points: list) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) in a top-row-first image of the pixels that contain the world points."""
    win = window_points(renderer, np.asarray(points))
    height = renderer.plan.size[1]
    return height - 1 - np.floor(win[:, 1]).astype(int), np.floor(win[:, 0]).astype(int)


def polygon_coverage(polygon: np.ndarray, width: int, height: int) -> np.ndarray:
    """Exact area of each pixel square inside a convex polygon (window coordinates), top first."""
    if _cross(polygon[1] - polygon[0], polygon[2] - polygon[0]) < 0:
        polygon = polygon[::-1]
    coverage = np.zeros((height, width))
    (x0, y0), (x1, y1) = np.floor(polygon.min(0)).astype(int), np.ceil(polygon.max(0)).astype(int)
    for y in range(max(y0, 0), min(y1, height)):
        for x in range(max(x0, 0), min(x1, width)):
            square = [np.array(p, float) for p in ((x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1))]
            for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
                square = _clip(square, a, b)
            if len(square) >= 3:
                px, py = np.array(square).T
                area = 0.5 * abs(np.dot(px, np.roll(py, -1)) - np.dot(py, np.roll(px, -1)))
                coverage[height - 1 - y, x] = area
    return coverage


def _cross(u: np.ndarray, v: np.ndarray) -> float:
    """z of the cross product of two 2D vectors."""
    return float(u[0] * v[1] - u[1] * v[0])


def _clip(points: list, a: np.ndarray, b: np.ndarray) -> list:
    """Sutherland-Hodgman: the part of a polygon on the left of the directed line a -> b."""
    def side(p: np.ndarray) -> float:
        return _cross(b - a, p - a)

    out = []
    for p, q in zip(points, points[1:] + points[:1], strict=True):
        sp, sq = side(p), side(q)
        if sp >= 0:
            out.append(p)
        if sp * sq < 0:
            out.append(p + (q - p) * (sp / (sp - sq)))
    return out


def min_distance(points: np.ndarray) -> float:
    """Smallest pairwise Euclidean distance of a (k >= 2, 2) set, brute force in row blocks."""
    best = math.inf
    for start in range(0, len(points), 512):
        block = points[start : start + 512]
        squared = np.sum((block[:, None, :] - points[None, :, :]) ** 2, axis=-1)
        squared[np.arange(len(block)), np.arange(start, start + len(block))] = math.inf
        best = min(best, float(squared.min()))
    return math.sqrt(best)


# --- triangle soups through the Backend contract -------------------------------------------

SOUP_SIZE = (64, 48)
"""Output size of the soup renders."""
TOP = {"eye": [0.0, 0.0, 10.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
       "fov": 40.0, "near": 1.0, "far": 30.0}
"""Looking straight down at the z = 0 plane from 10 units up."""
LOW = {"eye": [0.0, -1.0, 1.0], "target": [0.0, 6.0, 0.0], "up": [0.0, 0.0, 1.0],
       "fov": 60.0, "near": 0.5, "far": 20.0}
"""Low over the ground, looking along +y: triangles under and behind the eye cross near."""

BAD_GEOMETRY = {
    "crossing the near plane": np.array([[[-3.0, -2.0, 0.0], [3.0, -2.0, 0.0], [0.0, 12.0, 0.0]]]),
    "corners behind the eye": np.array([
        [[-4.0, -6.0, 0.0], [4.0, -6.0, 0.0], [0.5, 9.0, 0.0]],
        [[-1.0, 3.0, 0.3], [-2.0, -4.0, 2.5], [1.0, 4.0, 0.6]],
    ]),
    "all behind the eye": np.array([[[-2.0, -5.0, 0.0], [2.0, -5.0, 0.0], [0.0, -3.0, 0.0]]]),
    "beyond far and sideways": np.array([
        [[-30.0, 8.0, 0.0], [-2.0, 8.0, 0.0], [-10.0, 45.0, 0.0]],
        [[-1.0, 12.0, 0.0], [5.0, 12.0, 0.0], [1.0, 60.0, 0.0]],
    ]),
}
"""Triangles GL clips (or drops) that a naive rasterizer smears across the screen (seen
through LOW)."""


def soup_scene(triangles: np.ndarray) -> PreparedScene:
    """A prepared scene of (F, 3, 3) world triangles, coloured by index, origin at 0."""
    positions = np.asarray(triangles, np.float64)
    count = len(positions)
    colors = np.column_stack([np.arange(count) / max(count, 1), np.full(count, 0.5),
                              np.full(count, 0.25)])
    flat = positions.reshape(-1, 3)
    bounds = np.stack([flat.min(0), flat.max(0)])
    return PreparedScene(
        positions=positions.astype(np.float32),
        normals=face_normals(positions).astype(np.float32),
        colors=colors.astype(np.float32),
        origin=np.zeros(3),
        data_bounds=bounds,
        bounds=bounds,
        objects=count,
        background=np.array([1.0, 1.0, 1.0], np.float32),
    )


def soup_plan(scene: PreparedScene, camera: dict, size: tuple[int, int] = SOUP_SIZE) -> Plan:
    """One IF, no effects, the given camera (the pipeline's box only satisfies the schema)."""
    pipeline = Pipeline.model_validate({
        "scene": {"layers": [{"type": "boxes", "boxes": [
            {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}]}], "camera": camera},
        "output": {"size": list(size)},
        "frames": 1,
    })
    return make_plan(pipeline, scene)


def render_soup(backend: str, triangles: np.ndarray, camera: dict,
                size: tuple[int, int] = SOUP_SIZE,
                planned: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Depth, normal and albedo of one IF of the soup on a backend (top row first), planned
    for the triangles `planned` if given (the planner fits the clip planes to the scene)."""
    scene = soup_scene(triangles)
    plan = soup_plan(soup_scene(triangles if planned is None else planned), camera, size)
    with plugins.create(backend) as renderer:
        renderer.open(scene, plan)
        renderer.render(plan.samples.frame(0), plan.dirty(0))
        return {what: renderer.read(what) for what in ("depth", "normal", "albedo")}


def disc_fan(count: int = 23) -> np.ndarray:
    """A counter-clockwise fan around an off-grid centre, with irregular spokes (convex rim)."""
    rng = np.random.default_rng(5)
    angles = np.sort(rng.uniform(0, 2 * np.pi, count))
    centre = np.array([0.137, -0.071, 0.0])
    rim = centre + 2.6 * np.c_[np.cos(angles), np.sin(angles), np.zeros(count)]
    return np.array([[centre, rim[k], rim[(k + 1) % count]] for k in range(count)])


def quad_grid(nx: int = 5, ny: int = 4) -> np.ndarray:
    """Two triangles per cell of a grid whose inner vertices are jittered."""
    rng = np.random.default_rng(8)
    gx, gy = np.meshgrid(np.linspace(-3.0, 3.0, nx + 1), np.linspace(-2.2, 2.2, ny + 1))
    points = np.stack([gx, gy, np.zeros_like(gx)], -1)
    points[1:-1, 1:-1, :2] += rng.uniform(-0.25, 0.25, (ny - 1, nx - 1, 2))
    tris = []
    for j in range(ny):
        for i in range(nx):
            a, b, c, d = points[j, i], points[j, i + 1], points[j + 1, i + 1], points[j + 1, i]
            tris += [[a, b, c], [a, c, d]]
    return np.array(tris)


def banner_server(reply: bytes) -> tuple[str, threading.Event]:
    """A TCP server on a free port that sends `reply` to each connection (or stays silent)."""
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen()
    done = threading.Event()

    def serve() -> None:
        sock.settimeout(0.2)
        while not done.is_set():
            try:
                conn, _ = sock.accept()
            except TimeoutError:
                continue
            conn.sendall(reply)
            done.wait(30)
            conn.close()
        sock.close()

    threading.Thread(target=serve, daemon=True).start()
    return f"tcp://127.0.0.1:{sock.getsockname()[1]}", done


def warns_if(expected: bool, match: str, category: type[Warning] = UserWarning) -> Any:
    """pytest.warns of an mfpipe warning a test causes on purpose (a sub-pixel radius, one
    frame planned), where the case causes it; elsewhere nothing is caught, so an unexpected
    warning still shows."""
    return pytest.warns(category, match=match) if expected else contextlib.nullcontext()


SUBPIXEL = "barely leave their own pixel"
"""The plan's warning of an SSAO radius under a pixel on screen."""

STALLS = "stops resolving a .* difference after about"
"""The plan's warning of an accumulation format that rounds late frames away."""


def stalls(accumulation: dict, frames: int) -> bool:
    """Whether a plan of frames in the accumulation format warns that it stops resolving."""
    limit = resolvable_frames(accumulation["format"], accumulation.get("rounding", "nearest"))
    return limit is not None and frames > limit
