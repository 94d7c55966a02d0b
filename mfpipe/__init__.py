"""mfpipe: declarative progressive multi-frame rendering with interchangeable backends."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("mfpipe")
    """The installed distribution's version (pyproject.toml's)."""
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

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
    "__version__",
    "load",
    "progressive",
    "render",
    "to_srgb",
]
