"""The viewer against its targets (issue 16), in headless system Chromium: the built-in pipeline
on each backend, `mfpipe view` in its own process as users run it.

    python -m benchmarks.bench_viewer [--backends moderngl,warp] [--size 960x540] [--frames N]
                                      [--rounds 3]

Per backend it prints: the first image in the page after the page loads (ms since navigation
start); a drag step to its first new frame on screen (ms from the page sending the move); the
frame rate of accumulation at rest seen in the page (frame numbers over the times the page
showed them, from the first frame after the drag to frame n on screen) against the headless
Renderer's rate, as a ratio (median and range of the rounds' own ratios); and the cost of
encoding one frame as JPEG and as PNG (ms, the viewer's encode on the built-in image); the
others each the best of --rounds runs. Targets: first image <= 1000 ms, interaction <= 150 ms,
rest >= 90 % of headless. Not a test (no timing is asserted); it needs the whole machine: run
it with nothing else busy.
"""

from __future__ import annotations

import argparse
import re
import shutil
import signal
import statistics
import subprocess
import sys
import time
import warnings
from collections.abc import Callable

from playwright import sync_api as playwright

import mfpipe
from mfpipe.default import default_pipeline
from mfpipe.viewer.view import encode

WAIT_MS = 600_000
"""Longest wait for a page state (a full multi-frame at 960x540 takes tens of seconds)."""

POLL_MS = 200
"""How often a wait looks at the page: Playwright's default polls every animation frame, which
keeps headless Chromium compositing at 60 Hz and takes CPU from the server being measured."""


def best_ms(work: Callable[[], object], rounds: int = 5) -> float:
    """The fastest of rounds runs of work, ms (the least disturbed by other load)."""
    times = []
    for _ in range(rounds):
        started = time.perf_counter()
        work()
        times.append(time.perf_counter() - started)
    return 1000.0 * min(times)


def headless(backend: str, size: tuple[int, int], frames: int | None) -> dict[str, float]:
    """The headless Renderer's frames/s after frame 0, and the encode costs of its image."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        renderer = mfpipe.Renderer(default_pipeline(), backend, frames=frames, size=size)
    with renderer:
        renderer.step(1)
        started = time.perf_counter()
        renderer.run()
        rate = (renderer.frames - 1) / (time.perf_counter() - started)
        image = renderer.image()
    return {
        "headless_fps": rate,
        "jpeg_ms": best_ms(lambda: encode(image, "jpeg")),
        "png_ms": best_ms(lambda: encode(image, "png")),
    }


def serve(backend: str, size: tuple[int, int], frames: int | None) -> tuple[subprocess.Popen, str]:
    """`mfpipe view` of the built-in pipeline and the URL it prints once it listens."""
    command = [sys.executable, "-m", "mfpipe", "view", "--no-browser", "--port", "0"]
    command += ["--backend", backend, "--size", f"{size[0]}x{size[1]}"]
    command += ["--frames", str(frames)] if frames else []
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    for line in process.stderr:
        if found := re.search(r"(http://127\.0\.0\.1:\d+/\?token=\S+)", line):
            return process, found.group(1)
    raise RuntimeError(f"mfpipe view --backend {backend} printed no URL")


def in_page(url: str) -> dict[str, float]:
    """First image, interaction latency and the at-rest frame rate, as the page saw them."""
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    with playwright.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto(url)
        page.wait_for_function("window.mfpipe.log.length > 0", timeout=WAIT_MS, polling=POLL_MS)
        first = page.evaluate("window.mfpipe.log[0][2]")
        page.wait_for_function(
            "window.mfpipe.frame === window.mfpipe.frames", timeout=WAIT_MS, polling=POLL_MS
        )
        version = page.evaluate("window.mfpipe.version")
        box = page.locator("#image").bounding_box()
        assert box is not None
        x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
        page.evaluate("window.mfpipe.sentAt = null")
        page.mouse.move(x, y)
        page.mouse.down()
        page.mouse.move(x + 20, y, steps=1)
        page.mouse.up()
        page.wait_for_function(
            f"window.mfpipe.version > {version} && window.mfpipe.frame === window.mfpipe.frames",
            timeout=WAIT_MS,
            polling=POLL_MS,
        )
        state = page.evaluate("window.mfpipe")
        browser.close()
    shown = [entry for entry in state["log"] if entry[0] > version]
    rest = shown[1:]  # after the drag's frame, to frame n on screen (its PNG included)
    rate = (rest[-1][1] - rest[0][1]) / ((rest[-1][2] - rest[0][2]) / 1000.0)
    return {"first_ms": first, "interaction_ms": shown[0][2] - state["sentAt"], "page_fps": rate}


def measure(
    backend: str, size: tuple[int, int], frames: int | None, rounds: int
) -> dict[str, float]:
    """Every number of one backend: rounds of headless then the page (never both at once); the
    best of the rounds for each number (the least disturbed by other load on the machine), and
    for page / headless the median and range of each round's own ratio."""
    runs = []
    for _ in range(rounds):
        numbers = headless(backend, size, frames)
        process, url = serve(backend, size, frames)
        try:
            numbers.update(in_page(url))
        finally:
            process.send_signal(signal.SIGINT)
            process.wait(timeout=60)
        runs.append(numbers)
    best = {k: min(run[k] for run in runs) for k in ("first_ms", "interaction_ms")}
    best |= {k: min(run[k] for run in runs) for k in ("jpeg_ms", "png_ms")}
    best |= {k: max(run[k] for run in runs) for k in ("headless_fps", "page_fps")}
    ratios = [run["page_fps"] / run["headless_fps"] for run in runs]  # each round with its own
    best |= {"rest_ratio": statistics.median(ratios), "ratio_low": min(ratios)}
    best["ratio_high"] = max(ratios)
    return best


def table(results: dict[str, dict[str, float]], size: tuple[int, int]) -> str:
    """The markdown table of the README."""
    rows = [
        f"| backend ({size[0]}x{size[1]}) | first image | drag to new frame | at rest, page "
        "| headless | page / headless | encode JPEG | encode PNG |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for name, n in results.items():
        rows.append(
            f"| {name} | {n['first_ms']:.0f} ms | {n['interaction_ms']:.0f} ms "
            f"| {n['page_fps']:.2f} fps | {n['headless_fps']:.2f} fps | {n['rest_ratio']:.0%} "
            f"({n['ratio_low']:.0%}–{n['ratio_high']:.0%}) "
            f"| {n['jpeg_ms']:.0f} ms | {n['png_ms']:.0f} ms |"
        )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> None:
    """Measure each backend and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--backends", default="moderngl,warp")
    parser.add_argument("--size", default="960x540")
    parser.add_argument("--frames", type=int, help="override the built-in pipeline's n")
    parser.add_argument("--rounds", type=int, default=3, help="best of this many runs each")
    args = parser.parse_args(argv)
    width, height = (int(v) for v in args.size.split("x"))
    size = (width, height)
    results = {b: measure(b, size, args.frames, args.rounds) for b in args.backends.split(",")}
    print(table(results, size))
    print("targets: first image <= 1000 ms, drag to new frame <= 150 ms, page / headless >= 90 %")


if __name__ == "__main__":
    main()
