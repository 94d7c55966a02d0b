"""The backend contract (mfpipe.backends.base.Backend) holds for every registered backend."""

from __future__ import annotations

import pytest

from mfpipe import backends
from mfpipe.backends.base import Backend
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from mfpipe.schemas import Pipeline
from tests.conftest import boxes_pipeline

STATUS = {s.name: s for s in backends.status()}
EFFECTS = [{"type": "antialiasing"}, {"type": "ssao", "samples_per_frame": 4},
           {"type": "soft_shadows", "map_size": 64}]


def _open(name: str, effects: list) -> Backend:
    """A backend of the registry opened on a one-box scene (16 x 12 pixels)."""
    if not STATUS[name].available:
        pytest.skip(f"{name}: {STATUS[name].reason}")
    pipeline = Pipeline.model_validate(boxes_pipeline(
        [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}],
        effects=effects, frames=2, output={"size": [16, 12]}))
    scene = prepare_scene(pipeline.scene)
    backend = backends.create(name)
    backend.open(scene, make_plan(pipeline, scene))
    return backend


@pytest.mark.parametrize("name", sorted(STATUS))
def test_every_member_of_the_contract_is_there_before_open(name: str) -> None:
    """Every backend class has a name, capabilities, the class methods, and every instance
    the timing attributes (setup_times {} and pass_times empty before open)."""
    cls = backends._registered()[name].load()
    assert issubclass(cls, Backend) and cls.name == name
    assert isinstance(cls.capabilities, frozenset)
    assert isinstance(cls.live_resources(), int)
    backend = cls()
    assert backend.setup_times == {} and not backend.pass_times and backend.profile is False
    assert backend.plan is None
    backend.close()


@pytest.mark.parametrize("name", sorted(STATUS))
def test_live_resources_counts_what_open_allocates_and_close_frees(name: str) -> None:
    """live_resources() grows while a backend is open and is back where it was after close."""
    cls = backends._registered()[name].load()
    before = cls.live_resources()
    backend = _open(name, EFFECTS)
    try:
        assert cls.live_resources() > before
        assert all(isinstance(v, float) for v in backend.setup_times.values())
    finally:
        backend.close()
    assert cls.live_resources() == before
