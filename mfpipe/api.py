"""The backend-agnostic Python API: render a pipeline, or iterate over its progressive frames."""

from __future__ import annotations

import io
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mfpipe.contract import Plan
from mfpipe.imageio import encode, write_image
from mfpipe.scheduler import Renderer
from mfpipe.schemas import Pipeline

PipelineLike = Pipeline | dict | str | Path


@dataclass
class Result:
    """A finished multi-frame: the image and how it was made."""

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

    @property
    def frames(self) -> int:
        """Intermediate frames accumulated."""
        return len(self.frame_times)

    def save(self, path: str | Path) -> Path:
        """Write the image atomically; the extension picks the format (.png and .tif sRGB,
        .exr linear), with the backend and frame count in the file's metadata."""
        meta = {"backend": self.backend, "frames": self.frames, "frames_planned": self.plan.frames}
        return write_image(path, self.image, meta)

    def _repr_png_(self) -> bytes:
        """The image as sRGB PNG bytes, so a notebook shows a Result as a picture."""
        from matplotlib.image import imsave

        pixels = np.round(encode(self.image, ".png") * 255.0).astype(np.uint8)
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
    pipeline: PipelineLike,
    backend: str | list[str] | None = None,
    frames: int | None = None,
    size: tuple[int, int] | None = None,
    profile: bool = False,
) -> Result:
    """Render a pipeline's full multi-frame on a backend (default: the pipeline's first)."""
    with Renderer(pipeline, backend, frames, size, profile) as renderer:
        renderer.run()
        return Result(
            image=renderer.image(),
            plan=renderer.plan,
            backend=renderer.backend.name,
            frame_times=list(renderer.frame_times),
            pass_times={k: list(v) for k, v in renderer.backend.pass_times.items()},
            setup_times=dict(renderer.setup_times),
        )


def progressive(
    pipeline: PipelineLike,
    backend: str | list[str] | None = None,
    frames: int | None = None,
    size: tuple[int, int] | None = None,
    images: bool = False,
) -> Iterator[Progress]:
    """Yield after every intermediate frame; with images=True each Progress has the MF so far."""
    with Renderer(pipeline, backend, frames, size) as renderer:
        while not renderer.done:
            renderer.step()
            yield Progress(
                frame=renderer.frame,
                frames=renderer.frames,
                elapsed=sum(renderer.frame_times),
                image=renderer.image() if images else None,
            )
