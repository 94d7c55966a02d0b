"""Shared fixtures: every backend test runs once per registered backend.

A backend that cannot start here is reported with its reason: under CI (CI=true) that is a
failure, never a silent skip; on a developer's machine it is a skip that pytest -ra lists.
Set MFPIPE_TEST_BACKENDS=warp,moderngl to choose backends explicitly.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from mfpipe import backends


def _backend_names() -> list[str]:
    chosen = os.environ.get("MFPIPE_TEST_BACKENDS")
    if chosen:
        return [name.strip() for name in chosen.split(",") if name.strip()]
    return sorted(s.name for s in backends.status())


BACKENDS = _backend_names()


@pytest.fixture(params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    """The name of a backend that can start here (fails under CI if it cannot)."""
    (state,) = backends.status([request.param])
    if not state.available:
        message = f"backend {state.name} unavailable: {state.reason}"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return request.param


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


@pytest.fixture
def small_pipeline() -> dict:
    """A few boxes of different heights on a ground plane (the hand-made test scene)."""
    return boxes_pipeline(
        [
            {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2, "color": "#d95f02"},
            {"x": 1.5, "y": 0.2, "width": 1, "depth": 1.5, "height": 1, "color": "#1b9e77"},
            {"x": 0.3, "y": 1.8, "width": 2, "depth": 0.8, "height": 0.5, "color": "#7570b3"},
        ]
    )


def ground_hits(camera, size: tuple[int, int], ground_z: float) -> np.ndarray:
    """(H, W, 3) local points where the pixel centres' unjittered rays meet the plane z =
    ground_z, top row first (a float64 ray cast to check rendered pixels against)."""
    width, height = size
    tan_half = np.tan(np.radians(camera.fov) / 2)
    xs = ((np.arange(width) + 0.5) / width * 2 - 1) * tan_half * width / height
    ys = ((np.arange(height) + 0.5) / height * 2 - 1) * tan_half
    dx, dy = np.meshgrid(xs, ys[::-1])
    rotation, translation = camera.view[:3, :3], camera.view[:3, 3]
    eye = -rotation.T @ translation
    direction = np.stack([dx, dy, -np.ones_like(dx)], axis=-1) @ rotation
    return eye + ((ground_z - eye[2]) / direction[..., 2])[..., None] * direction
