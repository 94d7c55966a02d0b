"""The wheel holds every module and data file on disk: packages are found, not listed by hand
(a hand-kept list once left out mfpipe.sources, so the wheel could not import)."""

from __future__ import annotations

import fnmatch
import tomllib
from pathlib import Path

from setuptools import find_packages

ROOT = Path(__file__).parent.parent
SETUPTOOLS = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
SKIPPED = {"__pycache__"}


def folders_with_code() -> list[Path]:
    """Every folder under mfpipe/ that holds Python modules."""
    return sorted(
        {p.parent for p in (ROOT / "mfpipe").rglob("*.py") if SKIPPED.isdisjoint(p.parts)}
    )


def test_every_folder_of_modules_is_a_found_package() -> None:
    """Each folder of modules has an __init__.py, so the package finder the wheel is built
    with (pyproject's packages.find) includes it."""
    found = find_packages(str(ROOT), include=SETUPTOOLS["packages"]["find"]["include"])
    dotted = [".".join(f.relative_to(ROOT).parts) for f in folders_with_code()]
    assert sorted(found) == sorted(dotted)


def test_every_data_file_is_packaged() -> None:
    """Every file beside the modules that is not Python (shaders, YAML, JSON) matches a
    package-data pattern of its package, so the wheel carries it."""
    data = SETUPTOOLS["package-data"]
    missing = []
    for folder in folders_with_code():
        name = ".".join(folder.relative_to(ROOT).parts)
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
