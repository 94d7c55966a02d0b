"""The command line's argument values: sizes, frame counts, backend lists, time budgets, and
the pipeline a command works on."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from mfpipe_schemas import Pipeline


SCHEDULER_HELP = (
    "a Dask scheduler: local (2 worker processes here), local:N, or an address such as "
    "tcp://host:8786"
)
"""The help of every --scheduler (mfpipe.cluster names schedulers)."""


def scheduler(text: str) -> str:
    """'local', 'local:3' or an address, as given (a bad worker count refused here; an address is
    checked when it is used)."""
    from mfpipe.cluster import SchedulerError, parse_scheduler

    try:
        return str(parse_scheduler(text))
    except SchedulerError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def size(text: str) -> tuple[int, int]:
    """'1280x720' -> (1280, 720), each side in 1..MAX_SIZE."""
    from mfpipe_schemas.pipeline import MAX_SIZE

    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        message = f"{text!r} is not WIDTHxHEIGHT, e.g. 1280x720"
        raise argparse.ArgumentTypeError(message) from None
    if not (1 <= width <= MAX_SIZE and 1 <= height <= MAX_SIZE):
        raise argparse.ArgumentTypeError(f"{text!r}: each side must be 1 to {MAX_SIZE} pixels")
    return width, height


def tile(text: str) -> str | tuple[int, int]:
    """'auto', 'none' or '512x512' (each side in MIN_TILE..MAX_TARGET): output.tile."""
    from mfpipe_schemas.pipeline import MAX_TARGET, MIN_TILE

    if text in ("auto", "none"):
        return text
    width, height = size(text)
    if not (min(width, height) >= MIN_TILE and max(width, height) <= MAX_TARGET):
        message = f"{text!r}: each tile side must be {MIN_TILE} to {MAX_TARGET} pixels"
        raise argparse.ArgumentTypeError(message)
    return width, height


def frames(text: str) -> int:
    """'64' -> 64, in 1..MAX_FRAMES (the schema's bounds for n)."""
    from mfpipe_schemas.pipeline import MAX_FRAMES

    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= value <= MAX_FRAMES:
        raise argparse.ArgumentTypeError(f"{value} is not in 1..{MAX_FRAMES}")
    return value


def frames_or_auto(text: str) -> int | str:
    """'auto' (stop by the error estimate) or a frame count (see frames)."""
    return text if text == "auto" else frames(text)


def names(text: str) -> list[str]:
    """'moderngl,warp' -> ['moderngl', 'warp'] (backend names in preference order)."""
    found = [part.strip() for part in text.split(",") if part.strip()]
    if not found:
        raise argparse.ArgumentTypeError(f"{text!r} names no backend")
    return found


def backends(text: str) -> list[str]:
    """A backend preference list (see names) naming at least one registered backend; names of
    no registered one are a usage error with a "did you mean"."""
    from mfpipe.plugins import parse_spec, registered_names
    from mfpipe.suggest import hint

    found, known = names(text), registered_names()
    if any(parse_spec(spec)[0] in known for spec in found):
        return found
    close = hint(parse_spec(found[0])[0], known)
    message = f"no registered backend in {text!r}; {close + ' ' if close else ''}"
    raise argparse.ArgumentTypeError(f"{message}registered: {', '.join(known) or 'none'}")


EFFECT_NAMES = {
    "aa": "antialiasing",
    "dof": "depth_of_field",
    "ssao": "ssao",
    "shadows": "soft_shadows",
}
"""--effects' short names and the effect types they stand for (the types are accepted too)."""


def effects(text: str) -> list[str]:
    """'aa,ssao' -> ['antialiasing', 'ssao']; 'none' -> []; an unknown name is a usage error
    with a "did you mean"."""
    from mfpipe.suggest import hint

    given = [part.strip().lower() for part in text.split(",") if part.strip()]
    if given == ["none"]:
        return []
    known = {**EFFECT_NAMES, **{kind: kind for kind in EFFECT_NAMES.values()}}
    for name in given:
        if name not in known:
            close = hint(name, known)
            usage = f"use none or a list of {', '.join(EFFECT_NAMES)}"
            raise argparse.ArgumentTypeError(
                f"unknown effect {name!r}; {close + ' ' if close else ''}{usage}"
            )
    if not given:
        raise argparse.ArgumentTypeError(f"{text!r} names no effect (none: no effects)")
    return list(dict.fromkeys(known[name] for name in given))


def frame_list(text: str) -> list[int]:
    """'1,4,16' -> [1, 4, 16] (positive, sorted, unique)."""
    try:
        values = sorted({int(part) for part in text.split(",") if part.strip()})
    except ValueError:
        message = f"{text!r} is not a comma-separated list of integers"
        raise argparse.ArgumentTypeError(message) from None
    if not values or values[0] < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: frame counts must be >= 1")
    return values


def seconds(text: str) -> float:
    """'2s' -> 2.0, '500ms' -> 0.5 (a time budget)."""
    from mfpipe.accuracy.pareto import parse_seconds

    return parse_seconds(text)


def pipeline(path: str | None, up: str | None = None) -> Pipeline:
    """The pipeline in path, or the built-in default pipeline when path is None; up (y, z or
    auto) is the up axis of a mesh file given as path, refused for anything else."""
    if up is not None:
        from pathlib import Path

        from mfpipe.default import mesh_pipeline
        from mfpipe.errors import MfpipeError
        from mfpipe.loader import is_mesh_file

        if path is None or not is_mesh_file(Path(path)):
            raise MfpipeError(
                "--up: only for a mesh file given as PIPELINE (in a pipeline file, set the "
                "mesh layer's up_axis)"
            )
        return mesh_pipeline(Path(path), up)
    if path is None:
        from mfpipe.default import default_pipeline

        return default_pipeline()
    from mfpipe.loader import load

    return load(path)


def ranges(numbers: list[int]) -> str:
    """[1, 2, 3, 7] -> '1-3, 7'."""
    parts: list[str] = []
    for n in sorted(numbers):
        if parts and parts[-1].split("-")[-1] == str(n - 1):
            parts[-1] = f"{parts[-1].split('-')[0]}-{n}"
        else:
            parts.append(str(n))
    return ", ".join(parts)
