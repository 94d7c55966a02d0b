"""mfpipe: declarative progressive multi-frame rendering with interchangeable backends."""

from .api import Progress, Result, progressive, render
from .errors import BackendUnavailable, MfpipeError, OutputError, PipelineError, SceneError
from .loader import load
from .scheduler import Renderer
from .srgb import to_srgb

__all__ = [
    "BackendUnavailable",
    "MfpipeError",
    "OutputError",
    "PipelineError",
    "Progress",
    "Renderer",
    "Result",
    "SceneError",
    "load",
    "progressive",
    "render",
    "to_srgb",
]
