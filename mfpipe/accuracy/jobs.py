"""Jobs of the study: each a pure function of its inputs that renders and returns its rows.

A job is (stack, backend, sweep, setting, mode, frames). Mode `own` renders one multi-frame with
kernels built for its n (pipeline `frames: n`), as the paper does; mode `prefix` ("stopping
early", what a viewer shows while it refines) is one run at the largest n read back at every
checkpoint. Each readback is compared with the references on two regions, the whole `image` and
the `effect` region (mfpipe.accuracy.regions). Every reference is a pair of renders with two
seeds (mfpipe.references.Pair), so a job also returns the reference's noise floor on each
region. The rows are deterministic; the timing columns are filled in by the timing phase
(mfpipe.accuracy.timing), never here.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from dataclasses import asdict, dataclass, field

import numpy as np

from mfpipe import effects, metrics, references
from mfpipe.accuracy.regions import THRESHOLD, effect_region
from mfpipe.accuracy.variants import OFF, limit_of, most_accurate, settings, stacks, variants
from mfpipe.loader import load
from mfpipe.scheduler import Renderer
from mfpipe_schemas import Pipeline

STUDY_VERSION = "4"
"""Bump when what a job computes changes, so cached job rows (OUT/jobs/) are not reused."""
MODES = ("own", "prefix")
TIMING_COLUMNS = (
    "setup_seconds",
    "frame_ms_median",
    "frame_ms_min",
    "frame_ms_max",
    "frame_relative",
    "frame_relative_min",
    "frame_relative_max",
    "repeats",
)
"""What the timing phase adds to each row (None until it ran); frame_relative_min and _max are
the spread of frame_relative over the repeats: configurations whose spreads overlap cannot be
ranked by frame time."""
COLUMNS = (
    "stack",
    "backend",
    "sweep",
    "setting",
    "mode",
    "frames",
    "seconds",
    "reference",
    "region",
    "share",
    "rmse",
    "psnr",
    "ssim",
    "flip",
    "settings",
    *TIMING_COLUMNS,
    "truth",
)
"""The columns of a row, in rows.csv order; `share` is the region's share of the pixels,
`seconds` the modelled wall time setup_seconds + frames * frame_ms_median / 1000; `flip` is
measured on `own` rows against the converged reference only (None elsewhere and where FLIP is
not installed: it costs more than everything else a readback measures)."""
LABELS = ("stack", "sweep", "setting")
"""A job's labels: jobs that differ only in these render the same, and run once."""
TRUTHS = {"converged": "convergence", "independent": "convergence", "bias": "bias"}
"""The `truth` of rows against each kind of reference: the estimator's own limit (converged,
or computed independently by rays), or a ray-traced model of the same quantity (bias)."""
BIASED = frozenset(rule.type for rule in effects.RULES if rule.traced_truth == "bias")
"""Effects whose ray-traced reference is a model of the same quantity, not the estimator's own
limit (their rules' traced_truth; SSAO's is ray-traced ambient occlusion over its radius, bias
and intensity, which sees the occluders screen space cannot: off screen, hidden behind nearer
surfaces). A stack with one of them is compared with the ray-traced image
as its `bias` reference."""
REFERENCE_FACTOR = 16
"""References have at least this many times the largest n of the rows measured against them."""


def digest(value: object) -> str:
    """Content hash of JSON-able data (sorted keys)."""
    text = json.dumps(value, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


@dataclass(frozen=True)
class Reference:
    """A reference image a job needs: converged, independent or bias (see TRUTHS)."""

    kind: str
    backend: str
    data: dict
    frames: int = 0
    """Frames of a converged reference (0 for the ray-traced ones)."""

    @property
    def key(self) -> str:
        """Content hash identifying the image (jobs sharing it share one render)."""
        return digest([asdict(self), references.VERSION])


def make_reference(ref: Reference, use_cache: bool = True) -> references.Pair | None:
    """The reference pair; None for an independent or bias reference the stack does not have."""
    pipeline = load(ref.data)
    if ref.kind == "converged":
        return references.converged_pair(pipeline, ref.backend, ref.frames, use_cache)
    return references.independent_pair(pipeline, ref.backend, use_cache)


@dataclass(frozen=True)
class Job:
    """One multi-frame run of a variant on a backend, read back at `frames`."""

    stack: str
    backend: str
    sweep: str
    setting: str
    mode: str
    frames: tuple[int, ...]
    data: dict
    """The variant's pipeline data (its `frames` is replaced by max(frames))."""
    references: tuple[Reference, ...]
    """What it is compared with: its own converged limit, then the ray-traced reference
    (`independent`, or `bias` for a stack with a BIASED effect)."""
    region: tuple[Reference, ...]
    """Pairs (flattened) of each of its effects alone, converged, and no effect at all: the
    effect region is the union of the pixels each effect changes (mfpipe.accuracy.regions)."""
    threshold: float = THRESHOLD
    best: tuple[Reference, ...] = ()
    """Where its option moves the limit: the converged limit of the sweep's most accurate
    option (the gap between that and its own limit is what the option costs in the limit)."""

    @property
    def key(self) -> str:
        """Content hash of everything that determines the job's measurements (its cache file
        name); the labels are not part of it."""
        content = {k: v for k, v in asdict(self).items() if k not in LABELS}
        return digest([content, references.VERSION, STUDY_VERSION])

    @property
    def label(self) -> str:
        """One line for progress output."""
        n = self.frames[0] if self.mode == "own" else f"1..{self.frames[-1]}"
        return f"{self.backend} {self.stack} {self.sweep} {self.setting} {self.mode} n={n}"

    def labelled(self, entries: list[dict]) -> list[dict]:
        """Rows (or floors) of a job with the same key, with this job's labels."""
        return [{**e, **{k: getattr(self, k) for k in LABELS}} for e in entries]


@dataclass
class JobResult:
    """What a job returns: its rows, the planner's warnings and its references' noise floors."""

    rows: list[dict]
    warnings: list[str] = field(default_factory=list)
    floors: list[dict] = field(default_factory=list)
    """Per reference and region: the RMS of the pair's half difference (its own error)."""
    gaps: list[dict] = field(default_factory=list)
    """Per region: RMSE between its own limit and the most accurate option's (Job.best)."""


def _ray_traced(backend: str, data: dict) -> Reference:
    """The stack's ray-traced reference: `bias` where one of its effects is BIASED."""
    biased = any(e["type"] in BIASED for e in data["effects"])
    return Reference("bias" if biased else "independent", backend, data)


def _counts(frames: tuple[int, ...], extra: dict[str, tuple[int, ...]], sweep: str) -> tuple:
    """The frame counts of a sweep: the study's, and the sweep's own extra ones."""
    return tuple(sorted({*frames, *extra.get(sweep, ())}))


def plan_jobs(
    pipeline: Pipeline,
    backends: list[str],
    frames: tuple[int, ...],
    sweeps: tuple[str, ...],
    modes: tuple[str, ...] = MODES,
    reference_frames: int | None = None,
    threshold: float = THRESHOLD,
    extra_frames: dict[str, tuple[int, ...]] | None = None,
    extra_stacks: int | None = None,
    costlier: bool = True,
    prefixed: tuple[str, ...] | None = None,
) -> list[Job]:
    """Every job of a study: per backend, stack, sweep and setting, one `own` job per frame count
    and one `prefix` job (settings where nothing varies per frame get n = 1 only, no prefix);
    without costlier, a limit-moving option only up to the stack's as written (variants.options);
    `prefix` jobs only in the sweeps named by prefixed (every sweep when None).

    extra_frames adds frame counts to a sweep (the format sweep's 512), on the first
    extra_stacks stacks (every stack when None). References have reference_frames frames, or
    by default REFERENCE_FACTOR times the largest n measured against them (the stack's own as
    written: of every sweep; a limit-moving option's: of its sweep)."""
    jobs = []
    for backend in backends:
        for index, (stack, data) in enumerate(stacks(pipeline).items()):
            extended = extra_stacks is None or index < extra_stacks
            extra = (extra_frames or {}) if extended else {}
            largest = max((*frames, *(n for counts in extra.values() for n in counts)))
            main = reference_frames or REFERENCE_FACTOR * largest
            fixed = (_ray_traced(backend, data),)
            common = dict(stack=stack, backend=backend, threshold=threshold)
            common["region"] = _region(backend, data, main)
            for sweep, setting, variant in variants(data, sweeps, costlier):
                counts = _counts(frames, extra, sweep)
                own = reference_frames or REFERENCE_FACTOR * counts[-1]
                refs = (_converged(backend, limit_of(variant, data), data, main, own), *fixed)
                best = most_accurate(data, sweep, costlier)
                gap = (
                    ()
                    if best is None or setting == OFF
                    else (_converged(backend, best, data, main, own),)
                )
                common.update(sweep=sweep, setting=setting, data=variant, references=refs, best=gap)
                prefix = prefixed is None or sweep in prefixed
                jobs.extend(_variant_jobs(common, counts, modes if prefix else ("own",)))
    return jobs


def _converged(backend: str, limit: dict, stack: dict, main: int, own: int) -> Reference:
    """The converged reference of a limit: of `main` frames when it is the stack as written
    (every sweep's rows use it), else of `own`, its sweep's."""
    return Reference("converged", backend, limit, main if limit == stack else own)


def _region(backend: str, data: dict, frames: int) -> tuple[Reference, ...]:
    """The references of a stack's effect region: each effect alone as written, and none."""
    bare = Reference("converged", backend, {**data, "effects": []}, frames)
    return tuple(
        ref
        for effect in data["effects"]
        for ref in (Reference("converged", backend, {**data, "effects": [effect]}, frames), bare)
    )


def _variant_jobs(common: dict, counts: tuple[int, ...], modes: tuple[str, ...]) -> list[Job]:
    """The own-n jobs and the prefix job of one variant (n = 1 only where nothing varies)."""
    varies = bool(effects.varying(load(common["data"])))
    jobs: list[Job] = []
    if "own" in modes:
        jobs.extend(Job(mode="own", frames=(n,), **common) for n in (counts if varies else (1,)))
    if "prefix" in modes and varies and len(counts) > 1:
        jobs.append(Job(mode="prefix", frames=counts, **common))
    return jobs


def _measure(
    reference: np.ndarray, image: np.ndarray, regions: dict, with_flip: bool
) -> dict[str, dict]:
    """RMSE, PSNR, SSIM and (with_flip, where installed) FLIP of image against reference on
    each region (maps made once)."""
    x, y = reference[..., :3].astype(np.float64), image[..., :3].astype(np.float64)
    squared = (x - y) ** 2
    ssim = metrics.ssim_map(reference, image)
    inside = ~np.isnan(ssim[..., 0])
    flip = metrics.flip_map(reference, image) if with_flip and metrics.flip_available() else None
    out = {}
    for name, mask in regions.items():
        error = math.sqrt(metrics.masked_mean(squared, mask))
        out[name] = {
            "share": 1.0 if mask is None else float(np.mean(mask)),
            "rmse": error,
            "psnr": metrics.psnr_of(error),
            "ssim": metrics.masked_mean(ssim, inside if mask is None else inside & mask),
            "flip": None if flip is None else metrics.masked_mean(flip, mask),
        }
    return out


def _floors(job: Job, refs: list, regions: dict) -> list[dict]:
    """The noise floor of each of the job's references on each region (RMS of the pair's half
    difference), labelled like its rows."""
    out = []
    labels = {"backend": job.backend, **{k: getattr(job, k) for k in LABELS}}
    for ref, pair in zip(job.references, refs, strict=True):
        if pair is None:
            continue
        squared = pair.noise[..., :3].astype(np.float64) ** 2
        for region, mask in regions.items():
            error = math.sqrt(metrics.masked_mean(squared, mask))
            named = {"reference": pair.name, "truth": TRUTHS[ref.kind], "region": region}
            out.append({**labels, **named, "rmse": error, "psnr": metrics.psnr_of(error)})
    return out


def _gaps(job: Job, own: references.Pair | None, best: list, regions: dict) -> list[dict]:
    """RMSE between the job's own limit and the most accurate option's, on each region."""
    if own is None or not best:
        return []
    labels = {"backend": job.backend, **{k: getattr(job, k) for k in LABELS}}
    squared = (own.image[..., :3].astype(np.float64) - best[0].image[..., :3]) ** 2
    return [
        {**labels, "region": name, "rmse": math.sqrt(metrics.masked_mean(squared, mask))}
        for name, mask in regions.items()
    ]


def run_job(job: Job, refs: list, region: list, best: list | None = None) -> JobResult:
    """Render the job and return its rows; refs, region and best are make_reference's pairs
    for job.references, job.region and job.best (a missing independent or bias reference is
    None)."""
    images = [pair.image for pair in region]
    pairs = list(zip(images[::2], images[1::2], strict=True))
    regions = {"image": None, "effect": effect_region(pairs, job.threshold)}
    rows = []
    base: dict[str, object] = {"stack": job.stack, "backend": job.backend, "sweep": job.sweep}
    base.update(setting=job.setting, mode=job.mode, settings=settings(job.data), seconds=None)
    base.update(dict.fromkeys(TIMING_COLUMNS))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # the planner's warnings go into the report
        with Renderer({**job.data, "frames": max(job.frames)}, job.backend) as r:
            for count in job.frames:
                r.step(count - r.frame)
                image = r.image()
                for ref, pair in zip(job.references, refs, strict=True):
                    if pair is None:
                        continue
                    flip = job.mode == "own" and ref.kind == "converged"
                    for name, values in _measure(pair.image, image, regions, flip).items():
                        row = {**base, "frames": r.frame, "reference": pair.name}
                        row.update(region=name, truth=TRUTHS[ref.kind], **values)
                        rows.append({c: row[c] for c in COLUMNS})
    notes = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    notes = list(dict.fromkeys(notes))
    return JobResult(
        rows, notes, _floors(job, refs, regions), _gaps(job, refs[0], best or [], regions)
    )
