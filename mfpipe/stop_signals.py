"""Stop signals for long runs: SIGINT and SIGTERM end a render or a study after the frame or
job in progress (`mfpipe render`, `mfpipe accuracy`), a second one at once."""

from __future__ import annotations

import signal
import threading
from types import FrameType, TracebackType

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """A stop signal that could not wait for the end of a frame (a second one, or in set-up)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        super().__init__(signal.Signals(signum).name)

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process the signal ended."""
        return 128 + self.signum


class StopRequests:
    """SIGINT and SIGTERM handlers for one run (a render, a study), restored on exit.

    While `deferred` is set (a render's accumulation loop, a serial study), the first signal is
    only recorded in `signum`, so the run stops after the frame or job in progress; otherwise,
    or at a second signal, Interrupted is raised at once. Installed only in the main thread
    (the only one Python delivers signals to).
    """

    def __init__(self) -> None:
        self.signum: int | None = None
        self.deferred = False
        self._previous: dict[int, object] = {}

    def __enter__(self) -> StopRequests:
        if threading.current_thread() is threading.main_thread():
            for signum in STOP_SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)  # type: ignore[arg-type]

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        """Record the first signal while deferred; otherwise stop at once."""
        if self.deferred and self.signum is None:
            self.signum = signum
            return
        raise Interrupted(signum)
