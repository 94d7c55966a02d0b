"""Accuracy plots: error against frames and seconds per setting, and the error/seconds front.

Log axes get plain tick labels (0.2, 0.5, 1, 2): over less than a decade matplotlib's default
labels every minor tick in scientific notation and the labels run into each other.
"""

from __future__ import annotations

import math
from pathlib import Path

from mfpipe.imageio import atomic_path

REGIONS = ("image", "effect")


def _figure(size: tuple[float, float], rows: int, cols: int):
    """An explicit Figure on an Agg canvas and its axes: no pyplot, so the caller's backend (a
    notebook's inline one) and pyplot's figure list are left alone; fixed margins (a
    constrained layout measured every tick label again: 40 % of a study's plotting time)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.08, top=0.9, wspace=0.22, hspace=0.28)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, squeeze=False)


def log_ticks(axis, which: str, values: list[float]) -> None:
    """Log scale on the x or y axis with plain labels at 1, 2, 5 x 10^k when the values span
    under two decades (1 x 10^k only over wider spans) and no minor labels."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    values = [v for v in values if v > 0 and math.isfinite(v)]
    if not values:  # nothing to draw (an empty effect region): leave the axis linear
        return
    span = math.log10(max(values) / min(values))
    subs = (1.0, 2.0, 5.0) if span < 2 else (1.0,)
    scale = axis.xaxis if which == "x" else axis.yaxis
    (axis.set_xscale if which == "x" else axis.set_yscale)("log")
    scale.set_major_locator(LogLocator(base=10, subs=subs))
    scale.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    scale.set_minor_formatter(NullFormatter())


def plot_sweep(rows: list[dict], title: str, path: Path, target_psnr: float) -> Path:
    """Four panels (whole image and effect region x RMSE against frames and against seconds):
    a line per setting, solid for own-n multi-frames, dashed for prefixes of the largest n
    ("stopping early"); `off` in black; first frame counts at the target circled."""
    rows = [r for r in rows if not math.isnan(r["rmse"])]  # an empty region has no error
    fig, axes = _figure((11, 7.5), 2, 2)
    target_rmse = 10 ** (-target_psnr / 20)
    colours: dict[str, str] = {}
    seen: dict[str, list[float]] = {"frames": [], "seconds": []}
    for row_axes, region in zip(axes, REGIONS, strict=True):
        for setting in dict.fromkeys(r["setting"] for r in rows):
            for mode, style in (("own", "-"), ("prefix", "--")):
                mine = sorted(
                    (
                        r
                        for r in rows
                        if (r["setting"], r["mode"], r["region"]) == (setting, mode, region)
                    ),
                    key=lambda r: r["frames"],
                )
                if not mine:
                    continue
                frames = [r["frames"] for r in mine]
                seconds = [max(r["seconds"], 1e-6) for r in mine]
                errors = [max(r["rmse"], 1e-7) for r in mine]
                seen["frames"] += frames
                seen["seconds"] += seconds
                colour = "black" if setting == "off" else colours.get(setting)
                label = f"{setting} ({'own n' if mode == 'own' else 'prefix'})"
                for axis, xs in zip(row_axes, (frames, seconds), strict=True):
                    (line,) = axis.plot(xs, errors, style, marker=".", color=colour, label=label)
                    colours.setdefault(setting, line.get_color())
                    colour = line.get_color()
                    hit = next((k for k, r in enumerate(mine) if r["psnr"] >= target_psnr), None)
                    if hit is not None:
                        axis.plot(xs[hit], errors[hit], "o", ms=9, mfc="none", color=colour)
        for axis, label in zip(row_axes, ("frames accumulated", "render time (s)"), strict=True):
            axis.axhline(target_rmse, color="0.5", lw=0.8, ls=":")
            axis.set_xlabel(label)
            axis.set_ylabel(f"RMSE, {region} region")
            axis.grid(True, which="both", lw=0.3)
            errors = [max(r["rmse"], 1e-7) for r in rows if r["region"] == region]
            log_ticks(axis, "y", [*errors, target_rmse])
        log_ticks(row_axes[0], "x", seen["frames"])
        log_ticks(row_axes[1], "x", seen["seconds"])
    axes[0][0].legend(fontsize=7, ncol=2)
    fig.suptitle(
        f"{title}\nsolid: own n, dashed: prefix of the largest n; dotted: PSNR {target_psnr:g} dB;"
        " circle: first frame count there"
    )
    return _save(fig, path)


def plot_pareto(points: list[dict], best: list[dict], title: str, path: Path) -> Path:
    """Effect-region RMSE against seconds for every swept setting and n (colour: sweep), the
    Pareto front as a step line, its settings written beside it (one per 10 % step in error)."""
    fig, axes = _figure((9, 6), 1, 1)
    axis = axes[0][0]
    for sweep in dict.fromkeys(p["sweep"] for p in points):
        mine = [p for p in points if p["sweep"] == sweep]
        axis.plot(
            [p["seconds"] for p in mine],
            [max(p["rmse"], 1e-7) for p in mine],
            ".",
            ms=7,
            label=sweep,
        )
    if best:
        xs = [p["seconds"] for p in best]
        ys = [max(p["rmse"], 1e-7) for p in best]
        axis.step(xs, ys, where="post", color="black", lw=1, label="Pareto front")
        labelled = math.inf
        for p, x, y in zip(best, xs, ys, strict=True):
            if y > 0.9 * labelled:  # near-equal errors: one label for the step
                continue
            labelled = y
            axis.annotate(
                f"{p['sweep']}={p['setting']} n={p['frames']}",
                (x, y),
                fontsize=6,
                xytext=(4, 3),
                textcoords="offset points",
            )
    log_ticks(axis, "x", [p["seconds"] for p in points] or [1.0])
    log_ticks(axis, "y", [max(p["rmse"], 1e-7) for p in points] or [1.0])
    axis.set_xlabel("seconds (own multi-frame, synchronised frame times)")
    axis.set_ylabel("RMSE on the effect region vs converged")
    axis.grid(True, which="both", lw=0.3)
    axis.legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    """Write the figure as a PNG atomically."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    return path
