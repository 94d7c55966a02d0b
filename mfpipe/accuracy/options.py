"""The study's options checked before anything runs: sweeps and modes (a scheduler: mfpipe.cluster).

Each check raises StudyError with one line naming what is wrong and what is allowed, so the
command line only parses and prints.
"""

from __future__ import annotations

from mfpipe.accuracy.jobs import MODES
from mfpipe.accuracy.variants import SWEEPS
from mfpipe.errors import MfpipeError


class StudyError(MfpipeError):
    """An option of the study that cannot be used (an unknown sweep or mode)."""


def _names(text: str | None, known: tuple[str, ...], what: str) -> tuple[str, ...]:
    """Comma-separated names, each one of known (all of them when text is None or empty)."""
    if not text:
        return known
    names = tuple(part.strip() for part in text.split(",") if part.strip())
    unknown = sorted(set(names) - set(known))
    if unknown or not names:
        raise StudyError(f"unknown {what} {unknown or [text]}; known: {', '.join(known)}")
    return names


def study_sweeps(text: str | None) -> tuple[str, ...]:
    """'kernel,format' -> ('kernel', 'format'); every sweep when not given."""
    return _names(text, SWEEPS, "sweep(s)")


def study_modes(text: str | None) -> tuple[str, ...]:
    """'own,prefix' -> ('own', 'prefix'); both when not given."""
    return _names(text, MODES, "mode(s)")
