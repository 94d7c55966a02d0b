"""`mfpipe render`'s progress: a tqdm bar on a terminal; elsewhere (logs, pipes) a line per
PROGRESS_EVERY seconds with frame j/n, the time per frame and the ETA (from the wall time so
far, so it holds for a serial render and for blocks on a cluster alike)."""

from __future__ import annotations

import sys
import time
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from mfpipe.poster import TileProgress
    from mfpipe.render_file import Started

PROGRESS_EVERY = 1.0
"""Seconds between progress lines when stderr is not a terminal."""
LAST_FRAMES = 100
"""A progress line's time per frame is the mean over this many frames."""


class Progress:
    """The progress of one render: started by its Started, updated after each frame."""

    def __init__(self, quiet: bool) -> None:
        self.quiet = quiet
        self.total, self.label = 0, ""
        self.bar: Any = None
        self.last = -float("inf")
        self.began = time.monotonic()

    def start(self, start: Started) -> None:
        """The run's frame count and label (backend, size); opens the bar on a terminal."""
        width, height = start.size
        self.total, self.label = start.frames, f"{start.backend} {width}x{height}"
        self.began = time.monotonic()
        if not self.quiet and sys.stderr.isatty() and not start.tiled:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit="frame", file=sys.stderr, desc=self.label)

    def update(self, frame: int, seconds: list[float]) -> None:
        """Report that `frame` frames are accumulated (seconds: the time of each)."""
        if self.bar is not None:
            self.bar.update(frame - self.bar.n)
        elif not self.quiet and (time.monotonic() - self.last >= PROGRESS_EVERY or frame == 1):
            self.last = time.monotonic()
            recent = seconds[-LAST_FRAMES:]
            ms = 1000 * sum(recent) / len(recent)
            eta = (self.last - self.began) / frame * (self.total - frame)
            times = f"{ms:.1f} ms per frame, ETA {eta:.0f} s"
            print(
                f"{self.label}: frame {frame}/{self.total} ({times})",
                file=sys.stderr,
                flush=True,
            )

    def tile(self, at: TileProgress) -> None:
        """Report a tiled render's tile i/k and frame j/n, with the time left at the rate so
        far (a line per PROGRESS_EVERY seconds, on a terminal too)."""
        if self.quiet or time.monotonic() - self.last < PROGRESS_EVERY:
            return
        self.last = time.monotonic()
        print(
            f"{self.label}: tile {at.tile}/{at.tiles}, frame {at.frame}/{at.frames}, "
            f"ETA {at.eta:.0f} s",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        """End the bar (a no-op for line output)."""
        if self.bar is not None:
            self.bar.close()
