"""The study's output: a text table, rows.csv, report.json and the plots.

rows.csv has one row per (job readback, reference, region) with the columns of
mfpipe.accuracy.jobs.COLUMNS; report.json holds the rows, the per-frame cost of every setting,
the first frame count at the target PSNR, the Pareto fronts and the study's parameters. JSON has
no inf or NaN, so report.json writes null for them (PSNR of identical images, metrics of an
empty region) and `Report.from_json` restores them; rows.csv writes inf and nan.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from mfpipe.accuracy.jobs import COLUMNS
from mfpipe.accuracy.pareto import budget_stack, candidates, front
from mfpipe.imageio import atomic_path
from mfpipe.plots import plot_pareto, plot_sweep

TARGET_PSNR = 40.0
SERIES = ("backend", "stack", "sweep", "setting", "mode", "reference", "region")
"""The columns that name one curve (error against frames)."""


@dataclass
class Report:
    """All rows of an accuracy study and its parameters."""

    rows: list[dict] = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    target_psnr: float = TARGET_PSNR

    def series(self) -> dict[tuple, list[dict]]:
        """The rows by curve (SERIES columns), each by increasing frames."""
        out: dict[tuple, list[dict]] = {}
        for row in self.rows:
            out.setdefault(tuple(row[c] for c in SERIES), []).append(row)
        return {k: sorted(v, key=lambda r: r["frames"]) for k, v in out.items()}

    def reached(self) -> list[dict]:
        """Per curve: the first frame count (and seconds) whose PSNR reaches the target."""
        out = []
        for key, rows in self.series().items():
            hit = next((r for r in rows if r["psnr"] >= self.target_psnr), None)
            out.append(
                {
                    **dict(zip(SERIES, key, strict=True)),
                    "frames": hit["frames"] if hit else None,
                    "seconds": hit["seconds"] if hit else None,
                    "final_frames": rows[-1]["frames"],
                    "final_psnr": rows[-1]["psnr"],
                }
            )
        return out

    def frame_cost(self) -> list[dict]:
        """Per backend, stack, sweep and setting: seconds per frame of its largest own-n
        multi-frame (synchronised frame times, read-backs excluded), and its seconds."""
        largest: dict[tuple, dict] = {}
        for r in self.rows:
            if r["mode"] == "own" and r["reference"] == "converged" and r["region"] == "image":
                key = (r["backend"], r["stack"], r["sweep"], r["setting"])
                if key not in largest or r["frames"] > largest[key]["frames"]:
                    largest[key] = r
        names = ("backend", "stack", "sweep", "setting")
        return [
            {
                **dict(zip(names, k, strict=True)),
                "frames": r["frames"],
                "seconds": r["seconds"],
                "seconds_per_frame": r["seconds"] / r["frames"],
            }
            for k, r in largest.items()
        ]

    def fronts(self) -> dict[str, list[dict]]:
        """Per backend, the Pareto front of the budget stack (effect region, own n)."""
        stack = budget_stack(self.rows)
        backends = dict.fromkeys(r["backend"] for r in self.rows)
        return {b: front(candidates(self.rows, b, stack)) for b in backends}

    def table(self) -> str:
        """Per curve of the effect region: frames and seconds to the target, the PSNR of both
        regions at the largest n, and the cost per frame."""
        cost = {
            (c["backend"], c["stack"], c["sweep"], c["setting"]): c["seconds_per_frame"]
            for c in self.frame_cost()
        }
        image = {
            tuple(r[c] for c in SERIES[:-1]): r["final_psnr"]
            for r in self.reached()
            if r["region"] == "image"
        }
        head = (
            f"{'backend':<9}{'stack':<15}{'sweep':<13}{'setting':<18}{'mode':<7}{'reference':<13}"
            f"{'n@40dB':>7}{'s@40dB':>8}{'n':>5}{'dB image':>9}{'dB effect':>10}{'ms/frame':>9}"
        )
        caption = (
            f"n@40dB, s@40dB: first own n (or prefix read-back) at PSNR {self.target_psnr:g} dB "
            "on the effect region, and its seconds; dB image / dB effect: PSNR at the largest n"
        )
        lines = [caption, "", head, "-" * len(head)]
        for r in self.reached():
            if r["region"] != "effect":
                continue
            frames = "-" if r["frames"] is None else str(r["frames"])
            secs = "-" if r["seconds"] is None else f"{r['seconds']:.3f}"
            per = cost.get((r["backend"], r["stack"], r["sweep"], r["setting"]))
            lines.append(
                f"{r['backend']:<9}{r['stack']:<15}{r['sweep']:<13}{r['setting']:<18}"
                f"{r['mode']:<7}{r['reference']:<13}{frames:>7}{secs:>8}{r['final_frames']:>5}"
                f"{image[tuple(r[c] for c in SERIES[:-1])]:>9.1f}{r['final_psnr']:>10.1f}"
                f"{'-' if per is None else f'{1000 * per:.1f}':>9}"
            )
        return "\n".join(lines)

    def as_json(self) -> dict:
        """Everything report.json holds."""
        return {
            "meta": self.meta,
            "target_psnr": self.target_psnr,
            "frame_cost": self.frame_cost(),
            "reached": self.reached(),
            "pareto": self.fronts(),
            "rows": self.rows,
        }


RESTORED = ("rmse", "psnr", "ssim")
"""The measured columns whose null in report.json stands for inf or NaN (FLIP's null may also
mean that FLIP is not installed, so it stays None)."""


def _strict(value: object) -> object:
    """The value with every non-finite float replaced by None, for strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_strict(v) for v in value]
    return value


def _restored(row: dict) -> dict:
    """A row read from report.json with its null metrics back as floats: PSNR inf where the
    RMSE is 0 (identical images), NaN otherwise."""
    out = dict(row)
    for name in RESTORED:
        if name in out and out[name] is None:
            identical = name == "psnr" and out.get("rmse") == 0.0
            out[name] = math.inf if identical else math.nan
    return out


def report_from_json(data: dict) -> Report:
    """The Report that report.json holds (its rows, parameters and target)."""
    return Report(
        [_restored(r) for r in data["rows"]], data["meta"], data.get("target_psnr", TARGET_PSNR)
    )


def _text(folder: Path, name: str, text: str) -> Path:
    with atomic_path(folder / name) as tmp:
        tmp.write_text(text)
    return folder / name


def write_report(report: Report, folder: Path, plots: bool = True) -> list[Path]:
    """Write rows.csv, report.json, one plot per (backend, stack, sweep, reference) and one
    Pareto plot per backend; returns the paths written."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(COLUMNS), lineterminator="\n")
    writer.writeheader()
    writer.writerows(report.rows)
    written = [
        _text(folder, "rows.csv", buffer.getvalue()),
        _text(
            folder,
            "report.json",
            json.dumps(_strict(report.as_json()), indent=1, allow_nan=False),
        ),
    ]
    if not plots or not report.rows:
        return written
    groups: dict[tuple, list[dict]] = {}
    for r in report.rows:
        groups.setdefault((r["backend"], r["stack"], r["sweep"], r["reference"]), []).append(r)
    for (backend, stack, sweep, ref), rows in groups.items():
        path = folder / f"{backend}-{stack}-{sweep}-{ref}.png"
        title = f"{backend}: {stack}, {sweep} (vs {ref})"
        written.append(plot_sweep(rows, title, path, report.target_psnr))
    stack = budget_stack(report.rows)
    for backend, best in report.fronts().items():
        path = folder / f"{backend}-pareto.png"
        title = f"{backend}: {stack}, effect-region error against seconds (own n)"
        written.append(plot_pareto(candidates(report.rows, backend, stack), best, title, path))
    return written
