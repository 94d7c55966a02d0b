"""The timing phase: each distinct configuration timed alone, repeated, against a calibration.

Errors are deterministic and come from the jobs; times are not, so they are measured apart,
after every job has finished and with nothing else of the study running: each distinct
configuration (backend and pipeline data; the frame count aside, since a frame's cost does not
depend on n) once per round, `repeats` rounds, every other round in reverse order so that drift
hits all alike. A measurement opens a Renderer (its set-up: scene preparation, planning, the
backend's open), renders WARM frames, then times PAIRS blocks of frames (steady-state frames;
a plan of n = 1, such as `off`, is timed by restarting its one frame, the restarts not
counted). A fixed calibration configuration (the pipeline without effects) stays open for the
whole phase and a block of it is timed before and after every block of the configuration
(C, A, C, A, ..., C): each block over the geometric mean of the two calibration blocks on
either side (all within a fraction of a second) cancels the machine's drift and most of other
processes' load, and the median of these ratios over every pair of every repeat is the
configuration's `frame_relative` (ratios paired in time reproduced best between runs of the
study among the estimators tried: fastest block over fastest calibration block, pooled minima,
absolute times). A run of n frames is modelled as setup + n * frame, which a few full runs
check (`model_check`). The load average before and after is recorded, and a run whose load
exceeded the cores is marked `loaded`.
"""

from __future__ import annotations

import math
import os
import statistics
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

from mfpipe import effects
from mfpipe.accuracy.jobs import Job, digest
from mfpipe.accuracy.variants import settings
from mfpipe.loader import load
from mfpipe.scheduler import Renderer

WARM = 2
"""Frames rendered before a configuration's blocks are timed (and after every restart)."""
PAIRS = 4
"""Blocks of a configuration timed per measurement, each between two calibration blocks."""
BLOCK_SECONDS = 0.06
"""A timed block lasts at least this long (within MIN_BLOCK..MAX_BLOCK frames)."""
MIN_BLOCK, MAX_BLOCK = 2, 64
REPEATS = 3


@dataclass(frozen=True)
class Config:
    """What is timed: a backend and a pipeline (its frame count aside)."""

    backend: str
    data: dict

    @property
    def key(self) -> str:
        """Content hash (the same configuration in several sweeps has one key)."""
        return digest([self.backend, {k: v for k, v in self.data.items() if k != "frames"}])


@dataclass(frozen=True)
class Sample:
    """One measurement: set-up seconds, seconds per frame (median of its blocks), each block's
    log ratio to the calibration blocks around it (paired_logs), the block's frames and when."""

    setup: float
    frame: float
    logs: tuple[float, ...]
    block: int
    at: float

    @property
    def relative(self) -> float:
        """The measurement's frame time relative to the calibration: its median paired ratio."""
        return math.exp(statistics.median(self.logs))


def paired_logs(mine: list[float], around: list[float]) -> tuple[float, ...]:
    """log(block i / geometric mean of calibration blocks i and i + 1) for each block i of a
    measurement timed C, A, C, A, ..., C."""
    return tuple(
        math.log(x) - 0.5 * (math.log(around[i]) + math.log(around[i + 1]))
        for i, x in enumerate(mine)
    )


def configurations(jobs: list[Job]) -> dict[str, Config]:
    """The distinct configurations of the jobs, in first-seen order."""
    out: dict[str, Config] = {}
    for job in jobs:
        config = Config(job.backend, job.data)
        out.setdefault(config.key, config)
    return out


def calibration(data: dict, backend: str) -> Config:
    """The calibration configuration: the pipeline with no effects at all."""
    return Config(backend, {**data, "effects": []})


def _open(config: Config) -> tuple[Renderer, float]:
    """A Renderer of the configuration with frames for WARM and PAIRS blocks, and its set-up
    seconds (scene preparation, planning, the backend's open)."""
    started = time.perf_counter()
    renderer = Renderer({**config.data, "frames": WARM + PAIRS * MAX_BLOCK}, config.backend)
    return renderer, time.perf_counter() - started


def per_frame(renderer: Renderer, count: int) -> float:
    """Seconds per frame over count steady-state frames: an n = 1 plan's one frame restarted
    each time, the restarts left out of the time (a run of that plan renders its frame once,
    not restarts); a multi-frame that would run out of frames restarts first, untimed, and
    warms up again."""
    if renderer.frames == 1:
        total = 0.0
        for _ in range(count):
            renderer.restart()
            started = time.perf_counter()
            renderer.step(1)
            total += time.perf_counter() - started
        return total / count
    if renderer.frame + count > renderer.frames:
        renderer.restart()
        renderer.step(WARM)
    started = time.perf_counter()
    renderer.step(count)
    return (time.perf_counter() - started) / count


def block_size(estimate: float) -> int:
    """Frames of a block lasting about BLOCK_SECONDS at estimate seconds per frame."""
    return min(MAX_BLOCK, max(MIN_BLOCK, math.ceil(BLOCK_SECONDS / max(estimate, 1e-9))))


class Calibrator:
    """The calibration configuration, open for the whole phase: one block of it is timed on
    each call (use as a context manager)."""

    def __init__(self, config: Config) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.renderer, self.setup = _open(config)
            self.block = block_size(per_frame(self.renderer, WARM))
        self.config = config
        self.times: list[float] = []
        """Every block's seconds per frame, in order."""

    def __call__(self) -> float:
        """Seconds per frame of one calibration block (kept in times)."""
        self.times.append(per_frame(self.renderer, self.block))
        return self.times[-1]

    def __enter__(self) -> Calibrator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.renderer.close()


def measure(config: Config, calibrate: Callable[[], float]) -> Sample:
    """Open the configuration, render WARM frames, then time PAIRS blocks, each between two
    blocks of the calibration (calibrate() times one and returns its seconds per frame)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # n = 1 plans and format notes: the jobs report them
        renderer, setup = _open(config)
        with renderer:
            block = block_size(per_frame(renderer, WARM))
            around = [calibrate()]
            mine = []
            for _ in range(PAIRS):
                mine.append(per_frame(renderer, block))
                around.append(calibrate())
    logs = paired_logs(mine, around)
    return Sample(setup, statistics.median(mine), logs, block, time.perf_counter())


def full_run(config: Config, frames: int) -> float:
    """Wall seconds of one complete run of n frames: open, render, read the image back."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        started = time.perf_counter()
        with Renderer({**config.data, "frames": frames}, config.backend) as renderer:
            renderer.run()
            renderer.image()
    return time.perf_counter() - started


def _busy_seconds() -> float | None:
    """CPU seconds every core of the machine has been busy since boot (Linux), else None."""
    try:
        with open("/proc/stat") as stat:
            fields = [float(v) for v in stat.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0.0)
    return (sum(fields) - idle) / os.sysconf("SC_CLK_TCK")


@dataclass
class Machine:
    """The machine around a timing phase: load averages, cores, others' CPU use."""

    cores: int = field(default_factory=lambda: os.cpu_count() or 1)
    load_before: float = field(default_factory=lambda: os.getloadavg()[0])
    started: float = field(default_factory=time.perf_counter)
    busy: float | None = field(default_factory=_busy_seconds)
    mine: float = field(default_factory=lambda: sum(os.times()[:2]))

    def summary(self) -> dict:
        """Load average (1 min) before and after, cores, whether the load exceeded them, and
        the cores' worth of CPU that other processes used meanwhile (None where unknown)."""
        elapsed = max(time.perf_counter() - self.started, 1e-9)
        after, busy = os.getloadavg()[0], _busy_seconds()
        others = None
        if busy is not None and self.busy is not None:
            mine = sum(os.times()[:2]) - self.mine
            others = max(busy - self.busy - mine, 0.0) / elapsed
        return {
            "cores": self.cores,
            "load_before": self.load_before,
            "load_after": after,
            "loaded": max(self.load_before, after) > self.cores,
            "other_cores_busy": others,
            "seconds": elapsed,
        }


def summary(samples: list[Sample]) -> dict:
    """The timing columns of a configuration from its samples: set-up and frame times (median,
    min, max over the repeats) and its frame time relative to the calibration (the median
    paired ratio over every block of every repeat, and the min and max of the repeats' own:
    its spread, which says which others it cannot be told from)."""
    frames = [1000 * s.frame for s in samples]
    relative = [s.relative for s in samples]
    pooled = math.exp(statistics.median(x for s in samples for x in s.logs))
    return {
        "setup_seconds": statistics.median(s.setup for s in samples),
        "frame_ms_median": statistics.median(frames),
        "frame_ms_min": min(frames),
        "frame_ms_max": max(frames),
        "frame_relative": pooled,
        "frame_relative_min": min(relative),
        "frame_relative_max": max(relative),
        "repeats": len(samples),
    }


@dataclass
class Timings:
    """The timing phase's result: the timing columns per configuration key, and its notes."""

    columns: dict[str, dict] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


def time_configurations(
    configs: dict[str, Config],
    calibrate: Config,
    repeats: int = REPEATS,
    stop: Callable[[], bool] = lambda: False,
) -> Timings:
    """Time every configuration `repeats` times, interleaved, each block between calibration
    blocks; stop() is asked between measurements (True: return at once, meta["interrupted"]
    set)."""
    machine = Machine()
    samples: dict[str, list[Sample]] = {key: [] for key in configs}
    order = list(configs)
    with Calibrator(calibrate) as calibrator:
        measure(calibrate, calibrator)  # the first open of another renderer: not a sample
        for round_ in range(repeats):
            for key in order if round_ % 2 == 0 else order[::-1]:
                if stop():
                    return Timings(meta={"interrupted": True})
                samples[key].append(measure(configs[key], calibrator))
    blocks = [1000 * t for t in calibrator.times]
    meta = {
        "repeats": repeats,
        "pairs": PAIRS,
        "configurations": len(configs),
        "calibration": {
            "settings": settings(calibrate.data),
            "setup_seconds": calibrator.setup,
            "frame_ms_median": statistics.median(blocks),
            "frame_ms_min": min(blocks),
            "frame_ms_max": max(blocks),
            "blocks": len(blocks),
        },
    }
    return Timings(
        {key: summary(mine) for key, mine in samples.items()},
        {**meta, "machine": machine.summary()},
    )


MODEL_CHECKS = 3
"""Configurations whose full runs check the model setup + n * frame."""
CHECK_SECONDS = 1.0
"""A full run of the check is at most this long (modelled): fewer frames for a slow one."""


def model_check(configs: dict[str, Config], columns: dict[str, dict], frames: int) -> list[dict]:
    """Full runs of the configurations with the fastest, the median and the slowest frame (of
    those whose frames vary) against the model, measured / modelled; each of n = frames, or of
    fewer where its modelled run would take over CHECK_SECONDS."""
    varying = [k for k, c in configs.items() if effects.varying(load(c.data))]
    ranked = sorted(varying, key=lambda k: columns[k]["frame_ms_median"])
    if not ranked:
        return []
    picks = dict.fromkeys(ranked[int(i * (len(ranked) - 1) / 2)] for i in range(MODEL_CHECKS))
    out = []
    for key in picks:
        setup, frame = columns[key]["setup_seconds"], columns[key]["frame_ms_median"] / 1000
        n = max(1, min(frames, math.floor((CHECK_SECONDS - setup) / max(frame, 1e-9))))
        modelled = setup + n * frame
        measured = full_run(configs[key], n)
        out.append(
            {
                "settings": settings(configs[key].data),
                "frames": n,
                "measured_seconds": measured,
                "modelled_seconds": modelled,
                "ratio": measured / modelled,
            }
        )
    return out


def with_times(rows: list[dict], jobs: list[Job], columns: dict[str, dict]) -> list[dict]:
    """The rows with the timing columns of their configuration, and seconds modelled as
    setup_seconds + frames * frame_ms_median / 1000 (rows of untimed ones unchanged)."""
    key_of = {(j.backend, j.stack, j.sweep, j.setting): Config(j.backend, j.data).key for j in jobs}
    out = []
    for row in rows:
        timing = columns.get(
            key_of.get((row["backend"], row["stack"], row["sweep"], row["setting"]), "")
        )
        if timing is None:
            out.append(row)
            continue
        seconds = timing["setup_seconds"] + row["frames"] * timing["frame_ms_median"] / 1000
        out.append({**row, **timing, "seconds": seconds})
    return out
