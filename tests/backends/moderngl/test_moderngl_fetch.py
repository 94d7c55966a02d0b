"""moderngl with framebuffer fetch gives the bytes it gives without.

Where the driver has GL_EXT_shader_framebuffer_fetch (Mesa does), the accumulate pass reads
the multi-frame and its residual from the target it writes, one target instead of two, and the
shade pass reads the G-buffer position and the AO as (masked) attachments of its target instead
of sampling them; where it has not (NVIDIA's desktop drivers) they ping-pong and sample. Both
paths run here: the fallback is forced by making the extension look absent. Every format,
rounding, effect stack (with and without an SSAO or shadow pass, with passes that do not re-run
after frame 0) and a restart must give the same bytes, in every buffer read back.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import mfpipe
from mfpipe_moderngl import backend as moderngl_backend
from mfpipe_moderngl.context import FRAMEBUFFER_FETCH
from tests.helpers import require_available, warns_if

ROOT = Path(__file__).parents[3]
SIZE, FRAMES = (48, 32), 5
READS = ("accumulated", "frame", "depth", "normal", "albedo", "ao")
STACKS = ("all", "none", "ssao", "soft_shadows")
"""Effects of the default city: all, none, or one alone (geometry then runs in frame 0 only)."""
ACCUMULATIONS = {
    "rgba32f": {"format": "rgba32f"},
    "rgba16f": {"format": "rgba16f"},
    "rgba8": {"format": "rgba8", "rounding": "nearest"},
    "rgba8_stochastic": {"format": "rgba8", "rounding": "stochastic"},
}


@pytest.fixture(autouse=True)
def _moderngl() -> None:
    require_available("moderngl")


def pipeline(accumulation: dict, stack: str = "all") -> dict:
    """The default city with the stack's effects, accumulated in the given format."""
    data = mfpipe.load(ROOT / "mfpipe" / "default.yaml").model_dump()
    data["accumulation"] = accumulation
    if stack != "all":
        data["effects"] = [e for e in data["effects"] if e["type"] == stack]
    return data


def render(
    accumulation: dict, fetch: bool, monkeypatch: pytest.MonkeyPatch, stack: str = "all"
) -> list[bytes]:
    """The multi-frame after 2 and after FRAMES frames with every buffer, then the multi-frame
    again after a restart, with framebuffer fetch on (where the driver has it) or forced off."""
    if not fetch:
        monkeypatch.setattr(moderngl_backend, "has_framebuffer_fetch", lambda ctx: False)
    with warns_if(stack == "none", "nothing varies per frame: planning n = 1"):  # no effect
        renderer = mfpipe.Renderer(pipeline(accumulation, stack), "moderngl", frames=FRAMES,
                                   size=SIZE)
    with renderer:
        assert renderer.backend.session.fetch is (fetch and has_fetch(renderer))
        renderer.step(2)
        images = [renderer.image().tobytes()]
        renderer.run()
        images += [renderer.image(what).tobytes() for what in READS]
        renderer.restart()
        renderer.run()
        images.append(renderer.image().tobytes())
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
    assert in_place == ping_pong
    assert in_place[0] != in_place[1]  # the frames did move the image


@pytest.mark.parametrize("stack", STACKS)
def test_shading_in_place_gives_the_same_bytes(stack: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Byte-identical images and G-buffer, AO and frame read-backs with and without fetch, for
    stacks with and without the SSAO and shadow passes (the G-buffer it reads in place is
    left as the geometry pass wrote it, also where geometry does not re-run)."""
    assert render(ACCUMULATIONS["rgba32f"], True, monkeypatch, stack) == render(
        ACCUMULATIONS["rgba32f"], False, monkeypatch, stack)


def test_in_place_makes_one_target_where_the_driver_fetches() -> None:
    """One target (and one residual) with framebuffer fetch, the pair without it."""
    renderer = mfpipe.Renderer(pipeline(ACCUMULATIONS["rgba32f"]), "moderngl",
                               frames=FRAMES, size=SIZE)
    with renderer:
        accumulate = renderer.backend.passes["accumulate"]
        expected = 1 if has_fetch(renderer) else 2
        assert (len(accumulate.targets), len(accumulate.residuals)) == (expected, expected)
