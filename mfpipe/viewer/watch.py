"""The live pipeline file: poll it, and on each save load it as `mfpipe render` does.

Polling the file's modification time, size and inode every POLL seconds needs no dependency and
works on every file system (network and container mounts included, where inotify may not
fire); one stat call per poll costs nothing beside rendering. Editors that save by replacing the
file (a new inode) are seen as well as those that write in place.
"""

from __future__ import annotations

import asyncio
import copy
import os
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

from mfpipe.errors import MfpipeError
from mfpipe.loader import load

POLL = 0.3
"""Seconds between two looks at the file."""

VIEWER_SECTIONS = (("scene", "camera"), ("scene", "light"), ("effects",))
"""The parts of a pipeline the page edits (orbit and focus, the light sliders, the effects)."""


def stamp(path: Path) -> tuple[int, int, int] | None:
    """(mtime in ns, size, inode) of path, None while it does not exist (mid-save)."""
    try:
        info = os.stat(path)
    except OSError:
        return None
    return info.st_mtime_ns, info.st_size, info.st_ino


async def saves(path: Path, poll: float = POLL) -> AsyncIterator[dict[str, Any] | MfpipeError]:
    """Each new version of the file once it is saved: its pipeline data (model_dump), or the
    MfpipeError loading it raised (with the field path and line); a missing file is waited for."""
    last = stamp(path)
    while True:
        await asyncio.sleep(poll)
        now = stamp(path)
        if now is None or now == last:
            continue
        last = now
        try:
            yield (await asyncio.to_thread(load, path)).model_dump()
        except MfpipeError as exc:
            yield exc


def _get(data: dict[str, Any], section: tuple[str, ...]) -> Any:
    for key in section:
        data = data[key]
    return data


def merged(
    old_file: dict[str, Any], new_file: dict[str, Any], view: dict[str, Any]
) -> dict[str, Any]:
    """The new file's pipeline with the viewer's camera, light and effects kept where the file
    left that part as it was: an edit in the file wins, a part it did not touch stays as the
    page set it."""
    out = copy.deepcopy(new_file)
    for section in VIEWER_SECTIONS:
        if _get(old_file, section) == _get(new_file, section):
            *parents, key = section
            _get(out, tuple(parents))[key] = copy.deepcopy(_get(view, section))
    return out
