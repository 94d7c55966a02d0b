"""Accuracy plots: error vs frames and error vs seconds, log-log, one line per option."""

from __future__ import annotations

from pathlib import Path

from mfpipe.imageio import atomic_path


def plot_sweep(rows: list[dict], title: str, path: Path, target_psnr: float) -> Path:
    """One figure of two panels (RMSE vs frames, RMSE vs seconds); target crossings marked."""
    # An explicit Figure on an Agg canvas: no pyplot, so the caller's backend (a notebook's
    # inline one) and pyplot's figure list are left alone.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    FigureCanvasAgg(fig)
    by_frames, by_time = fig.subplots(1, 2)
    target_rmse = 10 ** (-target_psnr / 20)
    for option in dict.fromkeys(r["option"] for r in rows):
        mine = [r for r in rows if r["option"] == option]
        frames = [r["frames"] for r in mine]
        seconds = [max(r["seconds"], 1e-6) for r in mine]
        errors = [max(r["rmse"], 1e-7) for r in mine]
        (line,) = by_frames.loglog(frames, errors, marker=".", label=option)
        by_time.loglog(seconds, errors, marker=".", color=line.get_color())
        hit = next((k for k, r in enumerate(mine) if r["psnr"] >= target_psnr), None)
        if hit is not None:
            by_frames.plot(frames[hit], errors[hit], "o", ms=9, mfc="none", color=line.get_color())
            by_time.plot(seconds[hit], errors[hit], "o", ms=9, mfc="none", color=line.get_color())
    for axis, label in ((by_frames, "frames accumulated"), (by_time, "render time (s)")):
        axis.axhline(target_rmse, color="0.5", lw=0.8, ls="--")
        axis.set_xlabel(label)
        axis.set_ylabel("RMSE vs reference")
        axis.grid(True, which="both", lw=0.3)
    by_frames.legend(fontsize=8)
    fig.suptitle(f"{title}  (dashed: PSNR {target_psnr:g} dB; circle: first frame count there)")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    return path
