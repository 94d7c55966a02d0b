"""`mfpipe render`: run a pipeline with a progress bar and write the images, nothing lost.

The output folder is checked before any work; every file is written atomically; an interrupt
(Ctrl-C, SIGTERM) writes the multi-frame accumulated so far, with its frame count in the file's
metadata, and returns a non-zero exit code.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

from .imageio import check_output, write_image
from .scheduler import Renderer, with_overrides
from .schemas import Pipeline

INTERRUPTED_EXIT = 130


def pipeline_hash(pipeline: Pipeline) -> str:
    """A short content hash of the pipeline (after overrides), stored in the image metadata."""
    return hashlib.sha256(pipeline.model_dump_json().encode()).hexdigest()[:16]


def stage_path(output: Path, frames: int) -> Path:
    """Where the progressive stage after `frames` frames goes: NAME.f0004.EXT."""
    return output.with_name(f"{output.stem}.f{frames:04d}{output.suffix}")


def strip(images: list[np.ndarray], gap: int = 4) -> np.ndarray:
    """The images side by side with a white gap, like the paper's progressive figures."""
    height, _, channels = images[0].shape
    spacer = np.ones((height, gap, channels), np.float32)
    parts: list[np.ndarray] = []
    for image in images:
        parts.extend([image, spacer])
    return np.concatenate(parts[:-1], axis=1)


def render_to_file(
    pipeline: Pipeline,
    output: Path | None = None,
    backend: str | None = None,
    frames: int | None = None,
    size: tuple[int, int] | None = None,
    save_frames: list[int] | None = None,
    quiet: bool = False,
    interrupted: tuple[type[BaseException], ...] = (KeyboardInterrupt,),
) -> int:
    """Render and write; returns the exit code (0, or 130 after an interrupt)."""
    from tqdm import tqdm

    pipeline = with_overrides(pipeline, frames, size)
    output = Path(output) if output else pipeline.output.path
    check_output(output)
    with Renderer(pipeline, backend) as renderer:
        n = renderer.frames
        stages = sorted({f for f in save_frames or [] if f <= n})
        dropped = sorted(set(save_frames or []) - set(stages))
        if dropped:
            print(f"note: --save-frames {dropped} exceed n = {n}; not written", file=sys.stderr)
        for stage in stages:
            check_output(stage_path(output, stage))
        meta = {
            "backend": renderer.backend.name,
            "frames_planned": n,
            "pipeline": pipeline_hash(pipeline),
        }
        saved: list[np.ndarray] = []
        bar = tqdm(
            total=n,
            unit="frame",
            disable=quiet or None,
            file=sys.stderr,
            desc=f"{renderer.backend.name} {renderer.plan.size[0]}x{renderer.plan.size[1]}",
        )
        try:
            while not renderer.done:
                renderer.step()
                bar.update()
                if renderer.frame in stages:
                    image = renderer.image()
                    saved.append(image)
                    write_image(
                        stage_path(output, renderer.frame),
                        image,
                        {**meta, "frames": renderer.frame},
                    )
        except interrupted:
            bar.close()
            done = renderer.frame
            if done == 0:
                print("interrupted before the first frame: nothing written", file=sys.stderr)
                return INTERRUPTED_EXIT
            write_image(output, renderer.image(), {**meta, "frames": done, "interrupted": "yes"})
            print(f"interrupted: wrote {output} with {done} of {n} frames", file=sys.stderr)
            return INTERRUPTED_EXIT
        bar.close()
        write_image(output, renderer.image(), {**meta, "frames": n})
        if len(saved) > 1:
            write_image(
                output.with_name(f"{output.stem}.strip{output.suffix}"),
                strip(saved),
                {**meta, "frames": ",".join(map(str, stages))},
            )
        times = renderer.frame_times
        print(
            f"wrote {output}: {n} frames on {renderer.backend.name}, "
            f"{1000 * float(np.mean(times)):.1f} ms per frame",
            file=sys.stderr,
        )
    return 0
