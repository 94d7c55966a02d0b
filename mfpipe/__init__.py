"""mfpipe: declarative progressive multi-frame rendering with interchangeable backends.

The names below are imported on first use, so `import mfpipe` (and `mfpipe --version`) loads
no renderer, geodata or web server until one is asked for.
"""

from __future__ import annotations

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import TYPE_CHECKING

from mfpipe.errors import BackendUnavailable, MfpipeError, OutputError, PipelineError, SceneError
from mfpipe.extras import needs

try:
    __version__ = version("mfpipe")
    """The installed distribution's version (pyproject.toml's)."""
except PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

if TYPE_CHECKING:
    from mfpipe.api import Progress, Result, progressive, render
    from mfpipe.in_memory import extrude
    from mfpipe.loader import load
    from mfpipe.scheduler import Renderer
    from mfpipe.srgb import to_srgb
    from mfpipe.viewer.notebook import show

LAZY = {
    "Progress": "mfpipe.api",
    "Result": "mfpipe.api",
    "progressive": "mfpipe.api",
    "render": "mfpipe.api",
    "extrude": "mfpipe.in_memory",
    "load": "mfpipe.loader",
    "Renderer": "mfpipe.scheduler",
    "to_srgb": "mfpipe.srgb",
    "show": "mfpipe.viewer.notebook",
}
"""Each lazy name and the module it comes from."""


def __getattr__(name: str) -> object:
    """A name of LAZY, imported from its module on first use (mfpipe.show needs the notebook
    extra)."""
    if name not in LAZY:
        raise AttributeError(f"module 'mfpipe' has no attribute {name!r}")
    with needs("notebook" if name == "show" else "viewer", f"mfpipe.{name}"):
        value = getattr(import_module(LAZY[name]), name)
    globals()[name] = value  # found directly from now on
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *LAZY])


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
    "extrude",
    "load",
    "progressive",
    "render",
    "show",
    "to_srgb",
]
