"""Data notes: what a source repaired, skipped or drew as missing, reported as warnings."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar


class DataWarning(UserWarning):
    """Something in the data was repaired, skipped or drawn as missing (never silently)."""


_COLLECTED: ContextVar[list[str] | None] = ContextVar("data_notes", default=None)
"""The notes of the innermost collected() block, if any."""


def note(message: str) -> None:
    """Report a data note to the user (shown once per message by Python's warning filter) and
    to the enclosing collected() block."""
    collected = _COLLECTED.get()
    if collected is not None:
        collected.append(message)
    warnings.warn(message, DataWarning, stacklevel=3)


@contextmanager
def collected() -> Iterator[list[str]]:
    """Collect the messages of note() inside the block (they are still warned)."""
    notes: list[str] = []
    token = _COLLECTED.set(notes)
    try:
        yield notes
    finally:
        _COLLECTED.reset(token)
