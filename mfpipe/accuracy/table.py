"""The study's text table: one line per curve, then the timing phase and the planner's warnings.

Each line gives the frame count (and modelled seconds) after which the effect region stays at
the target PSNR, the PSNR at the largest n on both regions, the noise floor of the reference
the line is measured against (PSNR of its two seeds' half difference on the effect region:
errors under it cannot be ranked), and the timing phase's milliseconds per frame with their
spread over the repeats and relative to the calibration configuration.
"""

from __future__ import annotations

from typing import Protocol


class Report(Protocol):
    """What the table reads of a mfpipe.accuracy.report.Report (which imports this module)."""

    rows: list[dict]
    meta: dict
    target_psnr: float

    def reached(self) -> list[dict]:
        """Per curve, the frame count after which the target holds."""

    def frame_cost(self) -> list[dict]:
        """Per setting, the timing phase's columns."""

    def floors(self) -> dict[tuple, float]:
        """The references' noise floors as PSNR."""


HEAD = (
    f"{'backend':<9}{'stack':<15}{'sweep':<13}{'setting':<18}{'mode':<7}{'reference':<11}"
    f"{'truth':<12}{'n@40dB':>7}{'s@40dB':>8}{'n':>5}{'dB image':>9}{'dB effect':>10}"
    f"{'floor dB':>9}{'ms/frame':>9}{'spread':>8}{'rel':>6}"
)
WARNINGS_SHOWN = 3
"""Job labels listed per planner warning (the rest are counted)."""


def _number(value: float | None, form: str) -> str:
    return "-" if value is None else format(value, form)


def _curve(report: Report, r: dict, image: dict, floors: dict, cost: dict) -> str:
    """One line of the table."""
    key = (r["backend"], r["stack"], r["sweep"], r["setting"])
    timing = cost.get(key, {})
    median = timing.get("frame_ms_median")
    spread = None
    if median:
        spread = (timing["frame_ms_max"] - timing["frame_ms_min"]) / median * 100
    floor = floors.get((*key, r["reference"], "effect"))
    frames = "-" if r["frames"] is None else str(r["frames"])
    return (
        f"{r['backend']:<9}{r['stack']:<15}{r['sweep']:<13}{r['setting']:<18}{r['mode']:<7}"
        f"{r['reference']:<11}{r.get('truth', '-'):<12}{frames:>7}"
        f"{_number(r['seconds'], '.3f'):>8}{r['final_frames']:>5}"
        f"{image[(*key, r['mode'], r['reference'])]:>9.1f}{r['final_psnr']:>10.1f}"
        f"{_number(floor, '.1f'):>9}{_number(median, '.2f'):>9}"
        f"{'-' if spread is None else f'{spread:.0f}%':>8}"
        f"{_number(timing.get('frame_relative'), '.2f'):>6}"
    )


def curves(report: Report) -> list[str]:
    """The caption, the head and one line per curve of the effect region."""
    cost = {(c["backend"], c["stack"], c["sweep"], c["setting"]): c for c in report.frame_cost()}
    reached = report.reached()
    image = {
        (r["backend"], r["stack"], r["sweep"], r["setting"], r["mode"], r["reference"]): r[
            "final_psnr"
        ]
        for r in reached
        if r["region"] == "image"
    }
    truths = {
        (r["backend"], r["stack"], r["sweep"], r["setting"], r["reference"]): r["truth"]
        for r in report.rows
    }
    target = f"{report.target_psnr:g} dB"
    lines = [
        f"n@40dB, s@40dB: the own n (or prefix read-back) after which the effect region stays at "
        f"PSNR {target}, and its modelled seconds (set-up + n frames); dB image / dB effect: "
        "PSNR at the largest n; floor dB: the reference's own noise on the effect region (two "
        "seeds); ms/frame: median of the timing phase's repeats, spread (max - min) / median, "
        "rel: relative to the calibration configuration",
        "",
        HEAD,
        "-" * len(HEAD),
    ]
    floors = report.floors()
    for r in reached:
        if r["region"] != "effect":
            continue
        labels = (r["backend"], r["stack"], r["sweep"], r["setting"], r["reference"])
        lines.append(_curve(report, {**r, "truth": truths.get(labels)}, image, floors, cost))
    return lines


def timing_lines(meta: dict) -> list[str]:
    """What the timing phase measured, per backend: rounds, calibration, load, model check."""
    lines = []
    for backend, t in meta.get("timing", {}).get("backends", {}).items():
        machine, cal = t["machine"], t["calibration"]
        lines.append(
            f"timing {backend}: {t['configurations']} configurations x {t['repeats']} rounds "
            f"in {machine['seconds']:.1f} s; calibration ({cal['settings']}, no effects) "
            f"{cal['frame_ms_median']:.2f} ms/frame [{cal['frame_ms_min']:.2f}-"
            f"{cal['frame_ms_max']:.2f}], set-up {cal['setup_seconds']:.3f} s"
        )
        others = machine["other_cores_busy"]
        load = (
            f"  load average {machine['load_before']:.2f} -> {machine['load_after']:.2f} on "
            f"{machine['cores']} cores"
            + ("" if others is None else f", other processes busy {others:.2f} cores")
        )
        if machine["loaded"]:
            load += ": LOADED, the load exceeded the cores (rank by `rel`, rerun when quiet)"
        lines.append(load)
        for check in t["model_check"]:
            lines.append(
                f"  model check, {check['settings']} n={check['frames']}: measured "
                f"{check['measured_seconds']:.3f} s, set-up + n * frame "
                f"{check['modelled_seconds']:.3f} s (x{check['ratio']:.2f})"
            )
    walls = meta.get("walls")
    if walls:
        lines.append(
            f"walls: jobs (references included) {walls['jobs']:.1f} s, "
            f"timing phase {walls['timing']:.1f} s"
        )
    return lines


def warning_lines(meta: dict) -> list[str]:
    """The planner's warnings, each with the jobs that gave it."""
    found = meta.get("warnings", {})
    if not found:
        return []
    lines = ["planner warnings:"]
    for message, jobs in found.items():
        shown = ", ".join(jobs[:WARNINGS_SHOWN])
        more = f" and {len(jobs) - WARNINGS_SHOWN} more" if len(jobs) > WARNINGS_SHOWN else ""
        lines.append(f"  {message} ({shown}{more})")
    return lines


BIAS_NOTE = (
    "truth `bias`: against a ray-traced model of the same quantity, not the estimator's own "
    "limit (SSAO: ray-traced ambient occlusion over SSAO's radius, bias and intensity). "
    "Screen-space SSAO cannot see occluders that are off screen or hidden behind nearer "
    "surfaces, and takes what a surface hides as solid for one radius behind it: its rows "
    "level off at that model difference. `convergence` rows measure the estimator's own error."
)
"""What the table says under its curves when it has bias rows."""


def truth_lines(report: Report) -> list[str]:
    """The bias note, where the report has bias rows."""
    return [BIAS_NOTE] if any(r.get("truth") == "bias" for r in report.rows) else []


def scaled_lines(meta: dict) -> list[str]:
    """Which pass sizes the study scaled with the image (variants.at_size), where it did."""
    scaled = meta.get("scaled") or {}
    if not scaled:
        return []
    written = "x".join(map(str, meta["as_written_size"]))
    moved = ", ".join(f"{name} {a} -> {b}" for name, (a, b) in scaled.items())
    return [f"scaled with the image from the pipeline's {written}: {moved} (texels per pixel kept)"]


def report_table(report: Report) -> str:
    """Every part of the table, blank lines between."""
    parts = [curves(report), scaled_lines(report.meta), truth_lines(report)]
    parts.append(timing_lines(report.meta))
    parts.append(warning_lines(report.meta))
    return "\n\n".join("\n".join(p) for p in parts if p)
