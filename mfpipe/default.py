"""The built-in default pipeline (what `mfpipe render` draws without a pipeline file)."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from .loader import parse_text, validate
from .schemas import Pipeline

DEFAULT_NAME = "default.yaml"


def default_pipeline() -> Pipeline:
    """The default city; its output path is relative to the current directory."""
    text = files("mfpipe").joinpath(DEFAULT_NAME).read_text(encoding="utf-8")
    data, marks = parse_text(text, DEFAULT_NAME)
    return validate(data, DEFAULT_NAME, Path.cwd(), marks)
