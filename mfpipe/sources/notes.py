"""Data notes: what a source repaired, skipped or drew as missing, reported as warnings."""

from __future__ import annotations

import warnings


class DataWarning(UserWarning):
    """Something in the data was repaired, skipped or drawn as missing (never silently)."""


def note(message: str) -> None:
    """Report a data note to the user (shown once per message by Python's warning filter)."""
    warnings.warn(message, DataWarning, stacklevel=3)
