"""The backend-agnostic Python API: render a pipeline, or iterate over its progressive frames.

Warnings (data notes, effect notes) are issued once per call, at the caller's line.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mfpipe import legend
from mfpipe.agreement import AgreementReport
from mfpipe.caller_warnings import Attributed
from mfpipe.contract import Plan
from mfpipe.convergence import StopRule
from mfpipe.imageio import encode, write_image
from mfpipe.loader import load
from mfpipe.scheduler import CheckAgreement, Renderer, run_metadata, with_overrides
from mfpipe.sources.keys import LayerKeys
from mfpipe_schemas import Pipeline

PipelineLike = Pipeline | dict | str | Path | Any
"""A Pipeline, its dict, the path of a YAML/JSON pipeline or of a mesh file, or a mesh in
memory: a trimesh.Trimesh or (vertices, faces) arrays, z up."""
Size = tuple[int, int] | str
"""(width, height) in pixels, or 'WIDTHxHEIGHT' ('640x360')."""


@dataclass(repr=False)
class Result:
    """A finished multi-frame: the image and how it was made (the fields below).

    In a notebook a Result shows as its picture; print() gives one line.

    >>> result = mfpipe.render(size="320x180", frames=4)  # doctest: +SKIP
    >>> print(result)  # doctest: +SKIP
    <mfpipe.Result 320x180, 4 of 4 frames on moderngl, 30.2 ms per frame>
    >>> result.save("city.jpg")  # doctest: +SKIP
    """

    image: np.ndarray
    """(H, W, 4) float32 linear RGBA, top row first."""
    plan: Plan
    backend: str
    frame_times: list[float]
    """Seconds per intermediate frame (render + accumulate, synchronised)."""
    pass_times: dict[str, list[float]] = field(default_factory=dict)
    """Seconds per pass and frame (only with profile=True)."""
    setup_times: dict[str, float] = field(default_factory=dict)
    """Seconds for scene preparation and backend open (context, compile, upload)."""
    agreement: AgreementReport | None = None
    """The agreement check's figures per checkpoint and each backend's time (when asked for)."""
    stop_rule: StopRule | None = None
    """With frames: auto, the target and the error estimate at each check."""
    keys: tuple[LayerKeys, ...] = ()
    """The legend keys of the scene's mapped layers (mfpipe.legend draws and describes them)."""
    peak: float | None = None
    """With a scheduler: the largest |value| of any intermediate frame, which scales how far
    the serial render may be from this image (mfpipe.blocks.bound)."""

    @property
    def frames(self) -> int:
        """Intermediate frames accumulated."""
        return len(self.frame_times)

    def __repr__(self) -> str:
        """One line: size, frames, backend and time per frame (no pixels)."""
        height, width = self.image.shape[:2]
        ms = 1000.0 * sum(self.frame_times) / max(len(self.frame_times), 1)
        return (
            f"<mfpipe.Result {width}x{height}, {self.frames} of {self.plan.frames} frames on "
            f"{self.backend}, {ms:.1f} ms per frame>"
        )

    def save(self, path: str | Path) -> Path:
        """Write the image atomically; the extension picks the format (.png and .tif sRGB,
        .exr linear), with the backend and frame count in the file's metadata."""
        return write_image(path, self.image, self.metadata())

    def metadata(self) -> dict[str, str]:
        """What an image file of this result records: backend, frames, the stop rule's
        estimate (frames: auto), the agreement check's figures and the legend (JSON)."""
        meta = {
            "backend": self.backend,
            "frames": str(self.frames),
            "frames_planned": str(self.plan.frames),
            "legend": legend.metadata(self.keys),
        }
        return {**meta, **run_metadata(self.stop_rule, self.agreement)}

    def _repr_png_(self) -> bytes:
        """The image as sRGB PNG bytes, so a notebook shows a Result as a picture."""
        from matplotlib.image import imsave

        pixels = (encode(self.image, ".png") * 255.0 + 0.5).astype(np.uint8)  # halves up, as files
        buffer = io.BytesIO()
        imsave(buffer, pixels, format="png")
        return buffer.getvalue()


@dataclass
class Progress:
    """One step of a progressive render."""

    frame: int
    """Frames accumulated so far (1..n)."""
    frames: int
    """The multi-frame number n."""
    elapsed: float
    """Seconds of rendering so far (set-up excluded)."""
    image: np.ndarray | None = None
    """The multi-frame so far, when asked for."""


def render(
    pipeline: PipelineLike | None = None,
    backend: str | list[str] | None = None,
    frames: int | str | None = None,
    size: Size | None = None,
    profile: bool = False,
    check_agreement: CheckAgreement = None,
    scheduler: str | None = None,
) -> Result:
    """Render a pipeline's full multi-frame and return it as a Result.

    pipeline: a YAML/JSON pipeline file, a mesh file (.ply, .obj, .glb, ...), a mesh in memory
    (trimesh.Trimesh or (vertices, faces) arrays, z up), a dict, a Pipeline, or None for the
    built-in city (what `mfpipe render` draws). backend: a name
    ("moderngl", "warp", "warp:cuda") or a preference list (default: the pipeline's).
    frames: the frame count n, or "auto" (stop by the error estimate). size: (w, h) or
    "WxH". profile: time every pass (Result.pass_times). check_agreement (see
    scheduler.CheckAgreement): render the same frames on a second backend and compare.
    scheduler: "local", "local:N" or a Dask scheduler's address (mfpipe.cluster): the frames
    are rendered in blocks on its workers and merged in order (mfpipe.cluster_render), equal
    to the serial image within mfpipe.blocks.bound (Result.peak); needs a frame count.

    The Result has image ((H, W, 4) float32 linear RGBA), plan, backend, frames,
    frame_times, pass_times, setup_times, agreement, stop_rule and keys (the legend).

    >>> result = mfpipe.render(size="320x180", frames=4)  # doctest: +SKIP
    >>> result.save("city.png")  # doctest: +SKIP
    """
    if scheduler is not None:
        from mfpipe.blocks import serial_only

        serial_only([], check_agreement, profile)
        with Attributed():
            return _on_cluster(_pipeline(pipeline), backend, frames, size, scheduler)
    with (
        Attributed(),
        Renderer(_pipeline(pipeline), backend, frames, size, profile, check_agreement) as renderer,
    ):
        renderer.run()
        return Result(
            image=renderer.image(),
            plan=renderer.plan,
            backend=renderer.backend.name,
            frame_times=list(renderer.frame_times),
            pass_times={k: list(v) for k, v in renderer.backend.pass_times.items()},
            setup_times=dict(renderer.setup_times),
            agreement=renderer.agreement,
            stop_rule=renderer.stop_rule,
            keys=renderer.scene.keys,
        )


def _on_cluster(
    pipeline: PipelineLike,
    backend: str | list[str] | None,
    frames: int | str | None,
    size: Size | None,
    scheduler: str,
) -> Result:
    """render() with a scheduler: the blocks' merged image as a Result."""
    from mfpipe.cluster_render import render_on_cluster

    run = render_on_cluster(with_overrides(load(pipeline), frames, size), scheduler, backend)
    return Result(
        image=run.merged.image(),
        plan=run.plan,
        backend=run.merged.backend,
        frame_times=list(run.merged.seconds),
        setup_times=run.setup_times,
        keys=run.scene.keys,
        peak=run.merged.peak,
    )


def _pipeline(pipeline: PipelineLike | None) -> PipelineLike:
    """The pipeline given, or the built-in city for None."""
    if pipeline is None:
        from mfpipe.default import default_pipeline

        return default_pipeline()
    return pipeline


def progressive(
    pipeline: PipelineLike | None = None,
    backend: str | list[str] | None = None,
    frames: int | str | None = None,
    size: Size | None = None,
    images: bool = False,
) -> Iterator[Progress]:
    """Yield a Progress after every intermediate frame; with images=True each has the
    multi-frame so far. The arguments are render's (None: the built-in city).

    >>> for step in mfpipe.progressive(frames=4):  # doctest: +SKIP
    ...     print(step.frame, step.elapsed)
    """
    with Attributed():
        renderer = Renderer(_pipeline(pipeline), backend, frames, size)
    with renderer:
        while not renderer.done:
            renderer.step()
            yield Progress(
                frame=renderer.frame,
                frames=renderer.frames,
                elapsed=sum(renderer.frame_times),
                image=renderer.image() if images else None,
            )
