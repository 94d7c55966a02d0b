"""Backends side by side: IF time, MF time (n = 32) and set-up time per scene, effects, size.

Run ``pytest benchmarks/bench_backends.py --benchmark-group-by=param:scene,param:effects`` to
see the backends next to each other; ``python benchmarks/report.py RESULT.json`` makes the
markdown table with the warp/moderngl and all-effects/no-effects ratios.
"""

from __future__ import annotations

import warnings

import pytest

import mfpipe
from benchmarks.scenarios import pipeline

MF_FRAMES = 32


def renderer(backend: str, scene: str, effects: str, size: str, frames: int) -> mfpipe.Renderer:
    """An open renderer for the case (set-up is not part of the timed work)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 'nothing varies' for the no-effects stack
        return mfpipe.Renderer(pipeline(scene, effects, size, frames), backend=backend)


@pytest.mark.parametrize("measure", ["IF", "MF32"])
def test_frame_time(
    benchmark, backend: str, scene: str, effects: str, size: str, measure: str
) -> None:
    """IF: one intermediate frame in steady state; MF32: a whole 32-frame multi-frame."""
    frames = MF_FRAMES if measure == "MF32" else 10_000
    with renderer(backend, scene, effects, size, frames) as r:
        r.step(2)  # warm-up: first-use costs are set-up, not frame time
        if measure == "IF" and r.frames > 1:
            benchmark.pedantic(r.step, args=(1,), rounds=10, iterations=1, warmup_rounds=1)
        elif measure == "IF":  # n = 1 (no effects): the single frame, restarted each round
            benchmark.pedantic(lambda: (r.restart(), r.step(1)), rounds=10, warmup_rounds=1)
        else:
            benchmark.pedantic(lambda: (r.restart(), r.run()), rounds=3, warmup_rounds=1)
        benchmark.extra_info.update(
            {
                "frames": r.frames,
                "passes": [p.name for p in r.plan.passes],
                "triangles": r.scene.triangle_count,
            }
        )


def test_setup_time(benchmark, backend: str, scene: str, size: str) -> None:
    """Scene preparation + backend open (context, shader/kernel compile, upload)."""

    def open_and_close() -> None:
        renderer(backend, scene, "all", size, MF_FRAMES).close()

    benchmark.pedantic(open_and_close, rounds=3, iterations=1, warmup_rounds=1)
