"""A multi-frame rendered on a Dask cluster: its blocks (mfpipe.blocks) as tasks, merged here.

The scene is prepared once, here (the plan and the legend need it), and scattered to every
worker with the pipeline, so each worker receives it once; each worker opens a Renderer per
thread and keeps it for the run's blocks. Blocks are merged in block order as the prefix
arrives, whatever order they finish in, so the image does not depend on the cluster. A worker
lost mid-run costs only its blocks: Dask runs them again elsewhere (the scene has a copy on
every worker). A stop signal (deferred) ends the run after the next block finishes; the image
is then the mean of the frames merged so far, as a serial render stopped there would be.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from mfpipe import blocks, cluster
from mfpipe.contract import Plan, PreparedScene
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from mfpipe.stop_signals import StopRequests
from mfpipe_schemas import Pipeline

OnFrames = Callable[[int, list[float]], None]
"""Called as blocks finish with the frames finished so far and the seconds of each."""


@dataclass
class BlockRun:
    """A cluster render: the merged blocks, the plan and scene they render, how it ended."""

    merged: blocks.Merged
    plan: Plan
    scene: PreparedScene
    setup_times: dict[str, float] = field(default_factory=dict)
    signal: int | None = None

    @property
    def complete(self) -> bool:
        """Whether every frame of the multi-frame is merged."""
        return self.merged.frames == self.plan.frames


def render_on_cluster(
    pipeline: Pipeline,
    scheduler: str | cluster.Scheduler,
    backend: str | list[str] | None = None,
    stop: StopRequests | None = None,
    progress: OnFrames | None = None,
    planned: Callable[[Plan], None] | None = None,
    scene: PreparedScene | None = None,
) -> BlockRun:
    """Render the pipeline's multi-frame (overrides applied) on the named scheduler; planned is
    called with the plan once the cluster is up, before the blocks are sent; scene: the
    pipeline's scene prepared already (else prepared here)."""
    blocks.refuse(pipeline)
    started = time.perf_counter()
    scene = prepare_scene(pipeline.scene) if scene is None else scene
    plan = make_plan(pipeline, scene)
    run = BlockRun(blocks.Merged(), plan, scene, {"prepare": time.perf_counter() - started})
    spec = backend or pipeline.backends
    from dask.base import tokenize

    with cluster.client(scheduler) as client:
        shared = client.scatter([pipeline, scene], broadcast=True)
        if planned is not None:  # the cluster is up: the frames' clock starts here
            planned(plan)
        key = tokenize(pipeline.model_dump_json(), spec, shared[1].key)  # the scene's content
        futures = [
            client.submit(
                blocks.render_block, key, *shared, spec, a, b, key=f"mfpipe-{key}-{a}", pure=False
            )
            for a, b in blocks.split(plan.frames)
        ]
        run.signal = _merge(futures, run.merged, stop, progress)
    run.setup_times.update({f"worker:{k}": v for k, v in run.merged.setup.items()})
    return run


def _merge(
    futures: list[Any],
    merged: blocks.Merged,
    stop: StopRequests | None,
    progress: OnFrames | None,
) -> int | None:
    """Merge the blocks in order as they finish; returns the stop signal that ended it early."""
    from dask.distributed import as_completed

    index = {future.key: b for b, future in enumerate(futures)}
    waiting: dict[int, blocks.Partial] = {}
    following, finished, seconds = 0, 0, []
    for future in as_completed(futures):
        partial = future.result()
        waiting[index[future.key]] = partial
        finished += partial.stop - partial.start
        seconds.extend(partial.seconds)
        while following in waiting:  # block order: the sums add up the same on any cluster
            merged.add(waiting.pop(following))
            following += 1
        if progress is not None:
            progress(finished, seconds)
        if stop is not None and stop.signum is not None and following < len(futures):
            for left in futures:
                left.cancel()
            return stop.signum
    return None
