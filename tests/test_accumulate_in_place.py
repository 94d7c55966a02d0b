"""The moderngl accumulation in place (framebuffer fetch) gives the bytes of the ping-pong one.

Where the driver has GL_EXT_shader_framebuffer_fetch (Mesa does), the accumulate pass reads
the multi-frame and its residual from the target it writes, one target instead of two; where it
has not (NVIDIA's desktop drivers) it ping-pongs. Both paths run here: the fallback is forced by
making the extension look absent. Every format, rounding and a restart must give the same bytes.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

import mfpipe
from mfpipe.backends.moderngl import backend as moderngl_backend
from mfpipe.backends.moderngl.context import FRAMEBUFFER_FETCH
from tests.helpers import require_available

ROOT = Path(__file__).parent.parent
SIZE, FRAMES = (48, 32), 5
ACCUMULATIONS = {
    "rgba32f": {"format": "rgba32f"},
    "rgba16f": {"format": "rgba16f"},
    "rgba8": {"format": "rgba8", "rounding": "nearest"},
    "rgba8_stochastic": {"format": "rgba8", "rounding": "stochastic"},
}


@pytest.fixture(autouse=True)
def _moderngl() -> None:
    require_available("moderngl")


def pipeline(accumulation: dict) -> dict:
    """The default city with all its effects, accumulated in the given format."""
    data = mfpipe.load(ROOT / "mfpipe" / "default.yaml").model_dump()
    data["accumulation"] = accumulation
    return data


def render(accumulation: dict, fetch: bool, monkeypatch: pytest.MonkeyPatch) -> list[np.ndarray]:
    """The multi-frame after 2 and after FRAMES frames, then again after a restart, with the
    in-place path on (fetch, where the driver has it) or forced off."""
    if not fetch:
        monkeypatch.setattr(moderngl_backend, "has_framebuffer_fetch", lambda ctx: False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        renderer = mfpipe.Renderer(pipeline(accumulation), "moderngl", frames=FRAMES, size=SIZE)
    with renderer:
        assert renderer.backend.session.fetch is (fetch and has_fetch(renderer))
        renderer.step(2)
        images = [renderer.image()]
        renderer.run()
        images.append(renderer.image())
        renderer.restart()
        renderer.run()
        images.append(renderer.image())
    monkeypatch.undo()
    return images


def has_fetch(renderer: mfpipe.Renderer) -> bool:
    """Whether the EGL driver of the renderer's context offers framebuffer fetch."""
    return FRAMEBUFFER_FETCH in renderer.backend.session.res.ctx.extensions


@pytest.mark.parametrize("name", ACCUMULATIONS)
def test_in_place_and_ping_pong_give_the_same_bytes(
    name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Byte-identical multi-frames mid-way, at the end and after a restart, every format."""
    in_place = render(ACCUMULATIONS[name], True, monkeypatch)
    ping_pong = render(ACCUMULATIONS[name], False, monkeypatch)
    for a, b in zip(in_place, ping_pong, strict=True):
        assert a.tobytes() == b.tobytes()
    assert not np.array_equal(in_place[0], in_place[1])  # the frames did move the image


def test_in_place_makes_one_target_where_the_driver_fetches() -> None:
    """One target (and one residual) with framebuffer fetch, the pair without it."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        renderer = mfpipe.Renderer(pipeline(ACCUMULATIONS["rgba32f"]), "moderngl",
                                   frames=FRAMES, size=SIZE)
    with renderer:
        accumulate = renderer.backend.passes["accumulate"]
        expected = 1 if has_fetch(renderer) else 2
        assert (len(accumulate.targets), len(accumulate.residuals)) == (expected, expected)
