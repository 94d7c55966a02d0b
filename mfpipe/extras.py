"""Optional dependencies: the extra of pyproject.toml that installs each, and the one-line
error (errors.MissingExtra) that names it when a module of it is missing."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from mfpipe.errors import MissingExtra

MODULES = {
    "geodata": frozenset({"geopandas", "pyogrio", "pyproj", "pyarrow", "pandas"}),
    "viewer": frozenset({"aiohttp", "PIL"}),
    "notebook": frozenset({"anywidget", "ipywidgets", "traitlets", "PIL"}),
    "study": frozenset({"dask", "distributed", "warp"}),
}
"""The top-level modules each extra installs (pandas comes with geopandas)."""


@contextmanager
def needs(extra: str, what: str) -> Iterator[None]:
    """Turn a missing module of the extra, imported inside the block, into MissingExtra
    naming `what` needs it; any other missing module is left as it is."""
    try:
        yield
    except ModuleNotFoundError as exc:
        module = (exc.name or "").partition(".")[0]
        if module not in MODULES[extra]:
            raise
        raise MissingExtra(what, module, extra) from exc
