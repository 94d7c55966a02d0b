"""mfpipe: declarative progressive multi-frame rendering with interchangeable backends."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("mfpipe")
    """The installed distribution's version (pyproject.toml's)."""
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

from mfpipe.api import Progress, Result, progressive, render
from mfpipe.errors import BackendUnavailable, MfpipeError, OutputError, PipelineError, SceneError
from mfpipe.loader import load
from mfpipe.scheduler import Renderer
from mfpipe.srgb import to_srgb


def __getattr__(name: str) -> object:
    """mfpipe.show, imported on first use: `import mfpipe` need not load the web server."""
    if name == "show":
        from mfpipe.viewer.notebook import show

        return show
    raise AttributeError(f"module 'mfpipe' has no attribute {name!r}")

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
    "show",
    "to_srgb",
]
