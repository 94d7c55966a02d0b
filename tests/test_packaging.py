"""The wheel holds every package and data file on disk (pyproject maps folders by hand)."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

ROOT = Path(__file__).parent.parent
SETUPTOOLS = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
SKIPPED = {"__pycache__"}


def on_disk() -> dict[str, Path]:
    """Every package the mapped folders hold, by dotted name: a folder with an __init__.py."""
    found: dict[str, Path] = {}
    for name, folder in SETUPTOOLS["package-dir"].items():
        base = ROOT / folder
        for init in base.rglob("__init__.py"):
            parts = init.parent.relative_to(base).parts
            if SKIPPED.isdisjoint(parts):
                found[".".join((name, *parts))] = init.parent
    return found


def test_every_package_on_disk_is_packaged() -> None:
    """pyproject's packages list is exactly the packages in the mapped folders (it once left
    out mfpipe.sources, so the wheel could not import)."""
    assert sorted(SETUPTOOLS["packages"]) == sorted(on_disk())


def test_every_data_file_is_packaged() -> None:
    """Every file beside the modules that is not Python (shaders, YAML, JSON) matches a
    package-data pattern of its package, so the wheel carries it."""
    data = SETUPTOOLS["package-data"]
    missing = []
    for name, folder in on_disk().items():
        for path in folder.rglob("*"):
            inner = path.relative_to(folder)
            if (
                path.is_dir()
                or path.suffix in (".py", ".pyc")
                or not SKIPPED.isdisjoint(inner.parts)
            ):
                continue
            owner = next(p for p in path.parents if (p / "__init__.py").exists())
            if owner != folder:
                continue  # a subpackage's file: checked under that package
            if not any(fnmatch.fnmatch(str(inner), p) for p in data.get(name, [])):
                missing.append(f"{name}: {inner}")
    assert missing == []
