"""Render a pipeline to image files, nothing lost: what `mfpipe render` runs.

Every output path (the image, the stages of save_frames and their strip) is checked before the
backend starts; every file is written atomically (see imageio.atomic_path), so a failed run
leaves an existing file as it was. With a StopRequests of the caller's (the command line
installs its SIGINT and SIGTERM handlers), a stop signal during the accumulation ends the run
after the frame in progress and writes the multi-frame so far, with `frames` (the count) and
`interrupted=yes` in the file's metadata; Written.signal says which signal. A second signal, or
one before the first frame, raises stop_signals.Interrupted and writes nothing.
The image's metadata holds the legend (key `legend`, JSON, see mfpipe.legend); output.legend
right or bottom draws it beside the multi-frame in the same file, file as NAME.legend.png.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mfpipe import legend, legend_panel, plugins
from mfpipe.agreement import AgreementReport
from mfpipe.blocks import serial_only
from mfpipe.contract import Plan, PreparedScene
from mfpipe.convergence import StopRule
from mfpipe.imageio import check_output, write_image
from mfpipe.poster import Job, OnTile, render_poster, tiled_layout
from mfpipe.profile import table as profile_table
from mfpipe.scheduler import Renderer, run_metadata, with_overrides
from mfpipe.sources.keys import LayerKeys
from mfpipe.srgb import srgb_to_linear
from mfpipe.stop_signals import StopRequests
from mfpipe_schemas import Pipeline
from mfpipe_schemas.pipeline import MAX_TARGET


def pipeline_hash(pipeline: Pipeline) -> str:
    """A short content hash of the pipeline (after overrides), stored in the image metadata.

    The output path is left out: where the image goes does not change it.
    """
    text = pipeline.model_dump_json(exclude={"output": {"path"}})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def stage_path(output: Path, frames: int) -> Path:
    """Where the progressive stage after `frames` frames goes: NAME.f0004.EXT."""
    return output.with_name(f"{output.stem}.f{frames:04d}{output.suffix}")


def strip_path(output: Path) -> Path:
    """Where the side-by-side strip of the stages goes: NAME.strip.EXT."""
    return output.with_name(f"{output.stem}.strip{output.suffix}")


def legend_path(output: Path) -> Path:
    """Where output.legend: file puts the legend: NAME.legend.png."""
    return output.with_name(f"{output.stem}.legend.png")


def strip(images: list[np.ndarray], gap: int = 4) -> np.ndarray:
    """The images side by side with a white gap, like the paper's progressive figures."""
    height, _, channels = images[0].shape
    spacer = np.ones((height, gap, channels), np.float32)
    parts: list[np.ndarray] = []
    for image in images:
        parts.extend([image, spacer])
    return np.concatenate(parts[:-1], axis=1)


@dataclass(frozen=True)
class Started:
    """A render that has opened its backend and is about to accumulate."""

    backend: str
    size: tuple[int, int]
    frames: int
    """The multi-frame number n."""
    skipped: list[str]
    """'name (reason)' of each preferred backend before the one rendering that cannot start."""
    dropped: list[int]
    """Stages asked for beyond n: not written."""
    tiled: bool = False
    """Whether the render runs in tiles (progress by tile and frame)."""


@dataclass(frozen=True)
class Written:
    """What a render wrote, and how the run ended."""

    output: Path
    backend: str
    frames: int
    """Frames accumulated into the image written (0: nothing written)."""
    planned: int
    """The multi-frame number n."""
    frame_times: list[float]
    complete: bool
    """Whether the multi-frame is complete (all n frames, or frames: auto stopped)."""
    signal: int | None
    """The stop signal that arrived during the accumulation, or None."""
    stop_rule: StopRule | None
    agreement: AgreementReport | None
    profile: str | None
    """The per-pass profile table (mfpipe.profile.table) when profile was asked for."""
    missing_tiles: list[int] = dataclasses.field(default_factory=list)
    """A tiled render stopped early: the tiles (1-based, row by row) left transparent."""

    @property
    def agreed(self) -> bool:
        """Whether no agreement check was asked for or it passed."""
        return self.agreement is None or self.agreement.passed


OnFrame = Callable[[int, list[float]], None]
"""Called after each frame with the frames accumulated and the seconds of each."""


def render_to_file(
    pipeline: Pipeline,
    output: Path | None = None,
    backend: str | list[str] | None = None,
    frames: int | str | None = None,
    size: tuple[int, int] | None = None,
    save_frames: list[int] | None = None,
    check_agreement: bool | str | None = None,
    profile: bool = False,
    stop: StopRequests | None = None,
    started: Callable[[Started], None] | None = None,
    progress: OnFrame | None = None,
    scheduler: str | None = None,
    tile_progress: OnTile | None = None,
) -> Written:
    """Render and write the multi-frame (and the stages of save_frames, and their strip when
    more than one); OutputError before the backend starts for a path that cannot be written.
    stop: the caller's stop signals (see the module's docstring); started and progress are
    called when the accumulation starts and after each frame (with a scheduler: each block;
    tile_progress after each frame of each tile of a tiled render, see mfpipe.poster).
    scheduler (mfpipe.cluster): render the frames in blocks on Dask (mfpipe.cluster_render),
    or, tiled, each tile as a task (mfpipe.cluster_poster), the serial tiled file bit for bit."""
    pipeline = with_overrides(pipeline, frames, size)
    output = Path(output) if output else pipeline.output.path
    requested = sorted(set(save_frames or []))
    if scheduler is not None:
        serial_only(requested, check_agreement, profile)
    for path in _outputs(pipeline, output, requested):
        check_output(path)
    stop = stop if stop is not None else StopRequests()  # never entered: no signal arrives
    extras = {"save_frames": bool(requested), "check_agreement": bool(check_agreement)}
    scene, tiled = None, None
    if scheduler is None or _tiles_on_cluster(pipeline):
        scene, tiled = tiled_layout(pipeline, backend, extras)
    if tiled is not None:
        return _render_tiled(pipeline, tiled, output, stop, started, tile_progress, scheduler)
    if scheduler is not None:
        return _on_cluster(pipeline, output, backend, scheduler, stop, started, progress, scene)
    with Renderer(
        pipeline, backend, profile=profile, check_agreement=check_agreement, scene=scene
    ) as renderer:
        n = renderer.frames
        stages = [f for f in requested if f <= n]
        if started is not None:
            dropped = [f for f in requested if f > n]
            start = Started(
                renderer.backend.name, renderer.plan.size, n, _skipped(renderer), dropped
            )
            started(start)
        meta = {
            "backend": renderer.backend.name,
            "frames_planned": n,
            "pipeline": pipeline_hash(pipeline),
            "legend": legend.metadata(renderer.scene.keys),
        }
        saved = _accumulate(renderer, output, stages, meta, stop, progress)
        return _finish(renderer, output, meta, saved, stages, stop.signum)


def _tiles_on_cluster(pipeline: Pipeline) -> bool:
    """Whether a render on a scheduler may run in tiles: tiles given, or auto with a side over
    one target's (else its frames go in blocks: auto's memory rule needs the backend's own
    estimate, and the client of a cluster need not start a backend)."""
    tile = pipeline.output.tile
    if tile == "auto":
        return max(pipeline.output.size) > MAX_TARGET
    return tile != "none"


def _on_cluster(
    pipeline: Pipeline,
    output: Path,
    backend: str | list[str] | None,
    scheduler: str,
    stop: StopRequests,
    started: Callable[[Started], None] | None,
    progress: OnFrame | None,
    scene: PreparedScene | None,
) -> Written:
    """Render in blocks on the scheduler (mfpipe.cluster_render) and write the frames merged."""
    from mfpipe.cluster_render import render_on_cluster

    spec = backend or pipeline.backends
    label = f"{spec if isinstance(spec, str) else ','.join(spec)} on {scheduler}"

    def planned(plan: Plan) -> None:
        if started is not None:
            started(Started(label, plan.size, plan.frames, [], []))

    stop.deferred = True
    run = render_on_cluster(pipeline, scheduler, backend, stop, progress, planned, scene)
    done = run.merged.frames
    meta = {
        "backend": run.merged.backend,
        "frames_planned": run.plan.frames,
        "pipeline": pipeline_hash(pipeline),
        "legend": legend.metadata(run.scene.keys),
        "scheduler": scheduler,
    }
    if done:
        image = _with_legend(run.merged.image(), pipeline, run.scene.keys, output)
        extra = {} if run.complete else {"interrupted": "yes"}
        write_image(output, image, {**meta, "frames": done, **extra})
    return Written(
        output=output,
        backend=f"{run.merged.backend} ({scheduler})",
        frames=done,
        planned=run.plan.frames,
        frame_times=list(run.merged.seconds),
        complete=run.complete,
        signal=run.signal,
        stop_rule=None,
        agreement=None,
        profile=None,
    )


def _outputs(pipeline: Pipeline, output: Path, requested: list[int]) -> list[Path]:
    """Every file a render writes: the image, its stages, their strip, the legend file."""
    return (
        [output, *(stage_path(output, f) for f in requested)]
        + ([strip_path(output)] if len(requested) > 1 else [])
        + ([legend_path(output)] if pipeline.output.legend == "file" else [])
    )


def _skipped(renderer: Renderer) -> list[str]:
    """'name (reason)' of the preferred backends before the one rendering that cannot start."""
    specs = renderer.backend_spec
    specs = [specs] if isinstance(specs, str) else list(specs)
    skipped = []
    for state in plugins.status(specs):
        if state.available:
            break
        skipped.append(f"{state.name} ({state.reason})")
    return skipped


def _with_legend(
    image: np.ndarray, pipeline: Pipeline, keys: tuple[LayerKeys, ...], output: Path
) -> np.ndarray:
    """The multi-frame to write: with the legend beside it (output.legend right or bottom), or
    as it is, the legend then written to NAME.legend.png (file) or nowhere (none)."""
    where = pipeline.output.legend
    if where in ("right", "bottom"):
        return legend_panel.composite(image, keys, where)
    if where == "file":
        height, width = image.shape[:2]
        drawn = srgb_to_linear(legend_panel.panel(keys, where, (width, height)))
        write_image(legend_path(output), drawn, {"legend": legend.metadata(keys)})
    return image


def _accumulate(
    renderer: Renderer,
    output: Path,
    stages: list[int],
    meta: dict[str, object],
    stop: StopRequests,
    progress: OnFrame | None,
) -> list[np.ndarray]:
    """The accumulation loop, writing each stage as it is reached; the first stop signal is
    deferred to the end of the frame in progress. Returns the stages' images."""
    saved: list[np.ndarray] = []
    stop.deferred = True
    while not renderer.done and stop.signum is None:
        renderer.step()
        if progress is not None:
            progress(renderer.frame, renderer.frame_times)
        if renderer.frame in stages:
            image = renderer.image()
            saved.append(image)
            write_image(
                stage_path(output, renderer.frame), image, {**meta, "frames": renderer.frame}
            )
    return saved


def _finish(
    renderer: Renderer,
    output: Path,
    meta: dict[str, object],
    saved: list[np.ndarray],
    stages: list[int],
    signum: int | None,
) -> Written:
    """Write the multi-frame (marked interrupted when a signal ended it early; nothing before
    the first frame) and the strip of a complete run's stages."""
    done = renderer.frame
    if done:
        extra = {"interrupted": "yes"} if not renderer.done else {}
        run = run_metadata(renderer.stop_rule, renderer.agreement)
        image = _with_legend(renderer.image(), renderer.pipeline, renderer.scene.keys, output)
        write_image(output, image, {**meta, **run, "frames": done, **extra})
    if renderer.done and len(saved) > 1:
        write_image(
            strip_path(output), strip(saved), {**meta, "frames": ",".join(map(str, stages))}
        )
    times = list(renderer.frame_times)
    return Written(
        output=output,
        backend=renderer.backend.name,
        frames=done,
        planned=renderer.frames,
        frame_times=times,
        complete=renderer.done,
        signal=signum,
        stop_rule=renderer.stop_rule,
        agreement=renderer.agreement,
        profile=profile_table(renderer.backend, times)
        if renderer.backend.profile and done
        else None,
    )


def _render_tiled(
    pipeline: Pipeline,
    job: Job,
    output: Path,
    stop: StopRequests,
    started: Callable[[Started], None] | None,
    progress: OnTile | None,
    scheduler: str | None,
) -> Written:
    """Render in tiles streamed into output (mfpipe.poster; with a scheduler each tile a task,
    mfpipe.cluster_poster); the frames written are n, or 0 when a stop signal came before the
    first tile finished (the file then all transparent)."""
    plan, name = job.plan, job.backend.name
    label = name if scheduler is None else f"{name} on {scheduler}"
    if started is not None:
        started(Started(label, plan.size, plan.frames, [], [], tiled=True))
    meta: dict[str, object] = {
        "backend": name,
        "frames_planned": plan.frames,
        "pipeline": pipeline_hash(pipeline),
        "legend": legend.metadata(job.scene.keys),
        "frames": plan.frames,
    }
    if scheduler is None:
        poster = render_poster(job.backend, plan, job.scene, job.tile, output, meta, stop, progress)
    else:
        from mfpipe.cluster_poster import render_poster_on_cluster

        meta["scheduler"] = scheduler
        poster = render_poster_on_cluster(job, scheduler, job.spec, output, meta, stop, progress)
    complete = not poster.missing
    return Written(
        output=output,
        backend=name if scheduler is None else f"{name} ({scheduler})",
        frames=plan.frames if poster.done else 0,
        planned=plan.frames,
        frame_times=[poster.seconds / plan.frames] * (plan.frames if poster.done else 0),
        complete=complete,
        signal=stop.signum,
        stop_rule=None,
        agreement=None,
        profile=None,
        missing_tiles=poster.missing,
    )
