"""A multi-frame as contiguous blocks of kernel indices: each block's float64 sum of its frames,
and the merge of the sums, in block order, into the mean the serial render accumulates.

Frame i of a block is frame i of the serial render: the same samples (plan.samples.frame(i))
through the same passes, every pass run in a block's first frame (as in frame 0, so the passes
that do not vary hold what they hold in the serial render). A block's frames are read back and
summed in float64, which is exact to float64's rounding: the merged image is the float32
rounding of the mean. The serial render keeps the mean in float32 with a compensated residual
(conventions.compensated_blend), so the two differ by at most `bound` (its docstring derives
it). The split depends on n alone, never on the workers, so any cluster gives the same bits.
"""

from __future__ import annotations

import itertools
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from mfpipe.contract import PreparedScene
from mfpipe.errors import MfpipeError
from mfpipe.scheduler import Renderer
from mfpipe_schemas import Pipeline

MAX_BLOCKS = 32
"""At most this many blocks (tasks) per multi-frame: enough to balance and re-run a lost one,
few enough that the partial sums sent back stay a small multiple of the image."""
U32 = 2.0**-24
"""float32's unit roundoff."""
U64 = 2.0**-53
"""float64's unit roundoff."""
SECOND_ORDER = 1.0 + 2.0**-16
"""Covers the products of two roundoffs (u^2 terms) that the first-order bound leaves out."""


class BlockError(MfpipeError):
    """A pipeline that cannot be split into blocks (frames: auto, an 8- or 16-bit multi-frame)."""


def split(n: int, count: int = MAX_BLOCKS) -> list[tuple[int, int]]:
    """[start, stop) of min(n, count) contiguous blocks covering frames 0..n-1, the sizes
    differing by at most one (the first ones larger)."""
    blocks = min(n, count)
    size, extra = divmod(n, blocks)
    edges = [0]
    for b in range(blocks):
        edges.append(edges[-1] + size + (1 if b < extra else 0))
    return list(itertools.pairwise(edges))


def refuse(pipeline: Pipeline) -> None:
    """Raise BlockError, one line, for a pipeline whose multi-frame blocks cannot reproduce."""
    if pipeline.frames == "auto":
        raise BlockError(
            "--scheduler renders a fixed frame count: frames: auto decides frame by frame when "
            "to stop; give --frames N"
        )
    fmt = pipeline.accumulation.format
    if fmt != "rgba32f":
        raise BlockError(
            f"--scheduler needs accumulation.format rgba32f: the blocks' float64 sums give the "
            f"rgba32f mean, not the {fmt} one, which rounds every frame"
        )


def serial_only(stages: list[int], check_agreement: object, profile: bool) -> None:
    """Refuse, in one line, the options a render in blocks on workers cannot honour."""
    asked = [
        name
        for name, given in (
            ("save_frames", stages),
            ("check_agreement", check_agreement),
            ("profile", profile),
        )
        if given
    ]
    if asked:
        raise BlockError(
            f"--scheduler renders blocks of frames on workers; {', '.join(asked)} needs the "
            "serial render (leave out the scheduler)"
        )


@dataclass
class Partial:
    """One block's result: the sum of its frames and what the merge and its bound need."""

    start: int
    stop: int
    sums: np.ndarray
    """(H, W, 4) float64 sum of the block's intermediate frames."""
    peak: float
    """The largest |value| of any of its frames (the bound scales with it)."""
    seconds: list[float]
    """Seconds per frame (render and read-back)."""
    backend: str
    setup: dict[str, float] = field(default_factory=dict)
    """The Renderer's setup times when this block opened it ({} when it was open already)."""


_OPEN: dict[int, tuple[str, Renderer]] = {}
"""Per worker thread, the Renderer of the last scene it rendered (a GL context is its
thread's), so a worker opens each scene once, not once per block; closed when the thread
renders another scene, or when the worker's process ends."""


def _renderer(key: str, pipeline: Pipeline, scene: PreparedScene, backend: str | list[str]):
    """This thread's open Renderer for key, opened (and the previous one closed) when new."""
    thread = threading.get_ident()
    held = _OPEN.get(thread)
    if held is not None and held[0] == key:
        return held[1], False
    if held is not None:
        del _OPEN[thread]
        held[1].close()
    renderer = Renderer(pipeline, backend, check_agreement=False, scene=scene)
    _OPEN[thread] = (key, renderer)
    return renderer, True


def render_block(
    key: str,
    pipeline: Pipeline,
    scene: PreparedScene,
    backend: str | list[str],
    start: int,
    stop: int,
) -> Partial:
    """Frames start..stop-1 of the pipeline's multi-frame, summed in float64 (a Dask task;
    key names the pipeline and backend, so a worker reuses its open Renderer)."""
    renderer, opened = _renderer(key, pipeline, scene, backend)
    plan, device = renderer.plan, renderer.backend
    sums = np.zeros((plan.size[1], plan.size[0], 4), np.float64)
    peak, seconds = 0.0, []
    for i in range(start, stop):
        began = time.perf_counter()
        device.render(plan.samples.frame(i), plan.dirty(0 if i == start else i))
        frame = device.read("frame")
        sums += frame
        peak = max(peak, float(np.abs(frame).max()))
        seconds.append(time.perf_counter() - began)
    setup = dict(renderer.setup_times) if opened else {}
    return Partial(start, stop, sums, peak, seconds, device.name, setup)


def bound(image: np.ndarray, peak: float, frames: int) -> np.ndarray:
    """Per value, the most the serial rgba32f render can differ from the merged `image`.

    With u = 2^-24: the serial step y = r + ((IF - acc) - r) * w, w = fl(1 / (i + 1)), makes
    five roundings, each at most u |IF - mean| w; an error made at frame i is scaled by
    (i + 1) / n by the later steps, so they add up to at most 5u max|IF - mean| <= 10u peak.
    TwoSum keeps acc + residual exact and the image is acc: u |value| more. The merge sums in
    float64 (at most n 2^-53 peak) and rounds the mean once to float32 (u |value|). So
    |serial - merged| <= (2u |value| + 10u peak) (1 + 2^-16) + n 2^-53 peak.
    """
    first = 2.0 * U32 * np.abs(image.astype(np.float64)) + 10.0 * U32 * peak
    return first * SECOND_ORDER + frames * U64 * peak


@dataclass
class Merged:
    """Blocks merged in order: the sum of frames 0..frames-1, their peak and frame times."""

    sums: np.ndarray | None = None
    frames: int = 0
    peak: float = 0.0
    seconds: list[float] = field(default_factory=list)
    backend: str = ""
    setup: dict[str, float] = field(default_factory=dict)

    def add(self, partial: Partial) -> None:
        """Add the next block (it must start where the merged frames end)."""
        if partial.start != self.frames:
            raise ValueError(f"block {partial.start}..{partial.stop} after {self.frames} frames")
        if self.backend and partial.backend != self.backend:
            raise BlockError(
                f"blocks rendered on {self.backend} and on {partial.backend} (the workers differ "
                "in what they can start): name one backend"
            )
        if self.sums is None:
            self.sums = partial.sums.copy()
        else:
            self.sums += partial.sums
        self.frames = partial.stop
        self.peak = max(self.peak, partial.peak)
        self.seconds.extend(partial.seconds)
        self.backend = self.backend or partial.backend
        self.setup = self.setup or partial.setup

    def image(self) -> np.ndarray:
        """The mean of the merged frames, float32 (H, W, 4), top row first."""
        if self.sums is None:
            raise ValueError("no block merged")
        return (self.sums / self.frames).astype(np.float32)

    def bound(self) -> np.ndarray:
        """bound() of this image: how far the serial render of these frames may be from it."""
        return bound(self.image(), self.peak, self.frames)
