"""The backend contract (mfpipe.plugins.driver.Backend) holds for every registered backend."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mfpipe import BackendUnavailable, plugins
from mfpipe.conventions import noise_base
from mfpipe.plan import make_plan
from mfpipe.plugins.driver import Backend, PassTableBackend
from mfpipe.prepare import prepare_scene
from mfpipe_schemas import Pipeline
from tests.helpers import boxes_pipeline

STATUS = {s.name: s for s in plugins.status()}
# SSAO's radius: a few pixels at 16 x 12 (the auto one is under a pixel there, a plan warning)
EFFECTS = [{"type": "antialiasing"}, {"type": "ssao", "samples_per_frame": 4, "radius": 0.5},
           {"type": "soft_shadows", "map_size": 64}]


def _open(name: str, effects: list) -> Backend:
    """A backend of the registry opened on a one-box scene (16 x 12 pixels)."""
    if not STATUS[name].available:
        pytest.skip(f"{name}: {STATUS[name].reason}")
    pipeline = Pipeline.model_validate(boxes_pipeline(
        [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}],
        effects=effects, frames=2, output={"size": [16, 12]}))
    scene = prepare_scene(pipeline.scene)
    backend = plugins.create(name)
    backend.open(scene, make_plan(pipeline, scene))
    return backend


@pytest.mark.parametrize("name", sorted(STATUS))
def test_every_member_of_the_contract_is_there_before_open(name: str) -> None:
    """Every backend class has a name, capabilities, the class methods, and every instance
    the timing attributes (setup_times {} and pass_times empty before open)."""
    cls = plugins._registered()[name].load()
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
    cls = plugins._registered()[name].load()
    before = cls.live_resources()
    backend = _open(name, EFFECTS)
    try:
        assert cls.live_resources() > before
        assert all(isinstance(v, float) for v in backend.setup_times.values())
    finally:
        backend.close()
    assert cls.live_resources() == before


class _Recorder:
    """A pass implementation that records its runs into the session's log (numpy only)."""

    readable = frozenset(
        {"shadow_map", "depth", "normal", "albedo", "position", "ao", "frame", "accumulated"}
    )

    def __init__(self, session: list, scene: object, plan: object, passes: dict) -> None:
        self.log = session
        self.before = tuple(passes)
        self.size = plan.size  # type: ignore[attr-defined]

    def run(self, plan: object, frame: object) -> None:
        self.log.append(("run", type(self).__name__, frame.index))  # type: ignore[attr-defined]

    def accumulate(self, weight: float, noise_base: int) -> None:
        self.log.append(("accumulate", weight, noise_base))

    def read(self, what: str) -> np.ndarray:
        return np.zeros(self.size[::-1], np.float32)


def _table() -> dict[str, type]:
    """One recording class per pass name (the class name is the pass name)."""
    return {name: type(name, (_Recorder,), {})
            for name in ("shadow", "geometry", "ssao", "shade", "accumulate")}


class RecordingBackend(PassTableBackend):
    """A third backend in miniature: a pass table and the hooks, nothing else."""

    name = "recording"
    pass_table = _table()

    @classmethod
    def unavailable_reason(cls, device: str | None = None) -> str | None:
        return None

    @classmethod
    def live_resources(cls) -> int:
        return 0

    def start(self, plan: object) -> list:
        return []

    def check_size(self, what: str, size: tuple[int, int]) -> None:
        if max(size) > 64:
            raise BackendUnavailable(f"recording: the {what} exceeds 64")

    def upload(self, scene: object) -> None:
        pass

    def stop(self, session: object) -> None:
        pass

    def sync(self) -> None:
        pass


def _plan(effects: list) -> tuple:
    pipeline = Pipeline.model_validate(boxes_pipeline(
        [{"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}],
        effects=effects, frames=2 if effects else 1, output={"size": [16, 12]},
        accumulation={"format": "rgba8", "rounding": "stochastic", "seed": 3}))
    scene = prepare_scene(pipeline.scene)
    return scene, make_plan(pipeline, scene)


def test_the_plans_pass_list_drives_render_accumulate_and_read() -> None:
    """The shared render runs the dirty passes in plan.passes order (never accumulate), each
    made after the passes before it; accumulate gets the weight and conventions.noise_base of
    the frame rendered; read asks the pass that writes the buffer."""
    scene, plan = _plan(EFFECTS)
    with RecordingBackend() as backend:
        backend.open(scene, plan)
        names = [p.name for p in plan.passes]
        assert list(backend.passes.by_name) == names
        assert backend.passes["shade"].before == tuple(names[: names.index("shade")])
        backend.render(plan.samples.frame(1), frozenset(names))
        backend.accumulate(0.5)
        log = backend.session
        assert [entry[1] for entry in log[:-1]] == [n for n in names if n != "accumulate"]
        assert log[-1] == ("accumulate", 0.5, noise_base(1, plan.rounding_seed))
        assert "upload" in backend.setup_times
        assert backend.read("ao").shape == (12, 16)


def test_reads_without_the_writing_pass_and_limits() -> None:
    """No SSAO pass: read('ao') is ones; no shadow pass: read('shadow_map') is a ValueError;
    an unknown buffer too; a target above the backend's limit is refused by open()."""
    scene, plan = _plan([])
    with RecordingBackend() as backend:
        with pytest.raises(RuntimeError, match="not open"):
            backend.read("ao")
        backend.open(scene, plan)
        assert np.array_equal(backend.read("ao"), np.ones((12, 16), np.float32))
        with pytest.raises(ValueError, match="no shadow pass"):
            backend.read("shadow_map")
        with pytest.raises(ValueError, match="cannot read"):
            backend.read("nothing")  # type: ignore[arg-type]
        with pytest.raises(BackendUnavailable, match="output size"):
            backend.open(scene, dataclasses.replace(plan, size=(65, 8)))
        assert backend.session is None and backend.passes is None


def test_importing_the_backends_starts_nothing() -> None:
    """Importing every backend module (what `mfpipe backends` does) neither initialises warp
    nor makes a GL context: that waits for a backend's unavailable_reason or open."""
    import subprocess
    import sys

    code = (
        "import importlib, pkgutil, mfpipe_moderngl, mfpipe_warp\n"
        "for b in (mfpipe_moderngl, mfpipe_warp):\n"
        "    for m in pkgutil.walk_packages(b.__path__, b.__name__ + '.'):\n"
        "        importlib.import_module(m.name)\n"
        "try:\n    import warp._src.context as c\n"  # warp >= 1.10; before: warp.context
        "except ImportError:\n    import warp.context as c\n"
        "from mfpipe_moderngl import context\n"
        "assert c.runtime is None, 'warp initialised at import'\n"
        "assert not context._SHARED and context._probe.cache_info().currsize == 0\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr


def test_each_backend_implements_every_pass_the_planner_can_plan() -> None:
    """A backend's pass table is found from its package's modules (each class naming its
    pass in pass_name): it holds every pass of every effect rule and the core passes, with a
    memory estimate for each, so a new pass is one module per backend and no table entry."""
    from mfpipe.effects import RULES
    from mfpipe.plugins import _registered

    planned = {"geometry", "shade", "accumulate"}
    planned |= {p.name for rule in RULES for p in (*rule.passes_before, *rule.passes_after)}
    for name, entry in _registered().items():
        table = entry.load().pass_table
        assert set(table) == planned, name
        assert all(callable(getattr(impl, "memory", None)) for impl in table.values()), name
