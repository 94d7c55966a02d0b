"""What accuracy costs in time: error against a reference after each frame count, and the time.

For each effect stack (each effect alone, and all together), each backend and each option that
trades accuracy for time (kernel type, accumulation format, SSAO samples per frame, shadow map
size), the multi-frame is read back at the listed frame counts and compared with a converged
reference (and an independent one where the stack has one); the elapsed render time to get there
is summed from synchronised frame times, read-backs excluded.
"""

from __future__ import annotations

import csv
import io
import json
import warnings
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from mfpipe import effects, metrics, references
from mfpipe.effects import KERNEL_SWEEP, Sweep
from mfpipe.imageio import atomic_path
from mfpipe.loader import load
from mfpipe.plots import plot_sweep
from mfpipe.scheduler import Renderer
from mfpipe.schemas import Pipeline

DEFAULT_FRAMES = (1, 2, 4, 8, 16, 32, 64, 128, 256)
TARGET_PSNR = 40.0
FORMATS = (
    ("rgba8", "nearest"),
    ("rgba8", "stochastic"),
    ("rgba16f", "nearest"),
    ("rgba32f", "nearest"),
)
EFFECT_SWEEPS: dict[str, Sweep] = {
    sweep.name: sweep for rule in effects.RULES for sweep in rule.sweeps
}
"""The effects' own sweeps (their rules'), by name; effects sharing one are swept together."""
SWEEPS = (KERNEL_SWEEP.name, "format", *(n for n in EFFECT_SWEEPS if n != KERNEL_SWEEP.name))
"""Every sweep, in report order: the kernel, the accumulation format, then the effects' own."""


@dataclass
class Row:
    """One measurement: a variant of a stack on a backend after some frames."""

    stack: str
    sweep: str
    option: str
    backend: str
    frames: int
    seconds: float
    reference: str
    rmse: float
    psnr: float
    ssim: float
    flip: float | None = None


@dataclass
class Report:
    """All rows of an accuracy study, and where each variant first reached the target."""

    rows: list[Row] = field(default_factory=list)
    target_psnr: float = TARGET_PSNR

    def reached(self) -> list[dict]:
        """First frame count (and seconds) at which each variant's PSNR reaches the target."""
        out = []
        for key in dict.fromkeys(
            (r.stack, r.sweep, r.option, r.backend, r.reference) for r in self.rows
        ):
            rows = [
                r for r in self.rows if (r.stack, r.sweep, r.option, r.backend, r.reference) == key
            ]
            hit = next((r for r in rows if r.psnr >= self.target_psnr), None)
            out.append(
                {
                    "stack": key[0],
                    "sweep": key[1],
                    "option": key[2],
                    "backend": key[3],
                    "reference": key[4],
                    "frames": hit.frames if hit else None,
                    "seconds": hit.seconds if hit else None,
                    "final_psnr": rows[-1].psnr,
                }
            )
        return out

    def as_dicts(self) -> list[dict]:
        """The rows as plain dicts (for CSV and JSON)."""
        return [asdict(r) for r in self.rows]

    def table(self) -> str:
        """A text table: per variant, frames and seconds to the target and the final PSNR."""
        head = (
            f"{'stack':<15}{'sweep':<13}{'option':<20}{'backend':<10}{'ref':<13}"
            f"{'frames@40dB':>12}{'s@40dB':>9}{'final dB':>10}"
        )
        lines = [head, "-" * len(head)]
        for r in self.reached():
            frames = "-" if r["frames"] is None else str(r["frames"])
            secs = "-" if r["seconds"] is None else f"{r['seconds']:.3f}"
            lines.append(
                f"{r['stack']:<15}{r['sweep']:<13}{r['option']:<20}{r['backend']:<10}"
                f"{r['reference']:<13}{frames:>12}{secs:>9}{r['final_psnr']:>10.1f}"
            )
        return "\n".join(lines)


def stacks(pipeline: Pipeline) -> dict[str, dict]:
    """Each enabled effect alone, and all of them together ('all'), as pipeline data."""
    data = pipeline.model_dump()
    enabled = [e for e in data["effects"] if e["enabled"]]
    out = {e["type"]: {**data, "effects": [e]} for e in enabled}
    if len(enabled) > 1:
        out["all"] = {**data, "effects": enabled}
    return out


def _swept(data: dict, sweep: Sweep, option: object) -> dict:
    """The stack with the option set on every effect whose rule has this sweep."""
    swept = [
        sweep.apply(e, option) if sweep in effects.rule_for(e).sweeps else e
        for e in data["effects"]
    ]
    return {**data, "effects": swept}


def variants(data: dict, sweeps: tuple[str, ...]) -> Iterator[tuple[str, str, dict]]:
    """(sweep, option, pipeline data) for every option of the requested sweeps that applies;
    the pipeline as written ('base') when none applies."""
    own = {s.name for e in data["effects"] for s in effects.rule_for(e).sweeps}
    swept = False
    for name in SWEEPS:
        if name not in sweeps or (name != "format" and name not in own):
            continue
        swept = True
        if name == "format":
            for fmt, rounding in FORMATS:
                accumulation = {"format": fmt, "rounding": rounding, "seed": 0}
                yield "format", f"{fmt} {rounding}", {**data, "accumulation": accumulation}
            continue
        sweep = EFFECT_SWEEPS[name]
        for option in sweep.options:
            yield name, sweep.label.format(option), _swept(data, sweep, option)
    if not swept:
        yield "base", "as written", data


def reference_data(data: dict, sweep: str) -> dict:
    """What a sweep's variants converge against: the stack as written, or, where the option
    itself changes the limit (SSAO samples, shadow map size), its most accurate setting."""
    own = EFFECT_SWEEPS.get(sweep)
    if own is not None and own.moves_limit:
        return _swept(data, own, max(own.options))
    return data


def measure(
    data: dict, backend: str, checkpoints: list[int], refs: dict[str, np.ndarray]
) -> Iterator[tuple[int, float, str, dict]]:
    """Render to each checkpoint; yield (frames, seconds, reference name, metrics)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # format notes are what this study shows
        with Renderer({**data, "frames": max(checkpoints)}, backend) as r:
            for count in checkpoints:
                r.step(count - r.frame)
                image = r.image()
                for name, ref in refs.items():
                    values = {
                        "rmse": metrics.rmse(ref, image),
                        "psnr": metrics.psnr(ref, image),
                        "ssim": metrics.ssim(ref, image),
                        "flip": metrics.flip(ref, image) if metrics.flip_available() else None,
                    }
                    yield r.frame, float(sum(r.frame_times)), name, values


def accuracy(
    pipeline: Pipeline | dict | str,
    backends: list[str] | None = None,
    frames: tuple[int, ...] = DEFAULT_FRAMES,
    sweeps: tuple[str, ...] = SWEEPS,
    reference_frames: int = references.REFERENCE_FRAMES,
    use_cache: bool = True,
    progress: Callable[[str], None] | None = None,
) -> Report:
    """Error against the references after each frame count, per stack, variant and backend."""
    base = load(pipeline)
    report = Report()
    checkpoints = sorted(set(frames))
    for backend in backends or base.backends:
        for stack, data in stacks(base).items():
            independent = references.independent(load(data), backend, use_cache)
            converged: dict[str, np.ndarray] = {}
            for sweep, option, variant in variants(data, sweeps):
                target = reference_data(data, sweep)
                key = json.dumps(target, sort_keys=True, default=str)
                if key not in converged:
                    converged[key] = references.converged(
                        load(target), backend, reference_frames, use_cache
                    )
                refs = {"converged": converged[key]}
                if independent is not None and target is data:
                    refs[independent[0]] = independent[1]
                if progress:
                    progress(f"{backend} {stack} {sweep} {option}")
                for count, seconds, ref, values in measure(variant, backend, checkpoints, refs):
                    report.rows.append(
                        Row(stack, sweep, option, backend, count, seconds, ref, **values)
                    )
    return report


def write_report(report: Report, folder: Path) -> list[Path]:
    """Write rows.csv, report.json and one plot per (backend, stack, sweep, reference)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    rows = report.as_dicts()
    written = []
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    for name, text in (
        ("rows.csv", buffer.getvalue()),
        (
            "report.json",
            json.dumps(
                {"rows": rows, "reached": report.reached(), "target_psnr": report.target_psnr},
                indent=1,
            ),
        ),
    ):
        with atomic_path(folder / name) as tmp:
            tmp.write_text(text)
        written.append(folder / name)
    groups = dict.fromkeys((r["backend"], r["stack"], r["sweep"], r["reference"]) for r in rows)
    for group in groups:
        mine = [r for r in rows if (r["backend"], r["stack"], r["sweep"], r["reference"]) == group]
        backend, stack, sweep, ref = group
        path = folder / f"{backend}-{stack}-{sweep}-{ref}.png"
        written.append(
            plot_sweep(mine, f"{backend}: {stack}, {sweep} (vs {ref})", path, report.target_psnr)
        )
    return written
