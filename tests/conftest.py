"""Shared fixtures: every backend test runs once per registered backend.

A backend that cannot start here is reported with its reason: under CI (CI=true) that is a
failure, never a silent skip; on a developer's machine it is a skip that pytest -ra lists.
Set MFPIPE_TEST_BACKENDS=warp,moderngl to choose backends explicitly. Helpers that tests call
directly live in tests/helpers.py.
"""

from __future__ import annotations

import pytest

from tests.helpers import backends_under_test, boxes_pipeline, require_available

BACKENDS = backends_under_test()


@pytest.fixture(params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    """The name of a backend that can start here (fails under CI if it cannot)."""
    require_available(request.param)
    return request.param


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
