"""Save the view: the multi-frame as shown (PNG or EXR) and a pipeline YAML that renders it.

The YAML is the view's pipeline with the camera's eye and target (and a focal distance set by
a click) filled in and the output path pointing beside it, so `mfpipe render view-001.yaml`
renders the same view at the file's full size and frame count. Names count up (view-001,
view-002, ...) and never replace a file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mfpipe.imageio import write_image
from mfpipe.parse import validate

FORMATS = ("png", "exr")
"""Image formats the page can save in."""

MAX_NUMBER = 9999
"""Highest view number looked for in a folder."""


def free_stem(folder: Path, fmt: str) -> Path:
    """folder/view-NNN with the smallest NNN whose image, YAML and rendered image are all new."""
    for number in range(1, MAX_NUMBER + 1):
        stem = folder / f"view-{number:03d}"
        if not any(stem.with_name(stem.name + end).exists() for end in _ends(fmt)):
            return stem
    raise FileExistsError(f"{folder}: view-001 to view-{MAX_NUMBER} are all taken")


def _ends(fmt: str) -> tuple[str, str, str]:
    """The suffixes of a saved view's image, its YAML and the image the YAML renders."""
    return f".{fmt}", ".yaml", f".render.{fmt}"


def pipeline_text(data: dict[str, Any], stem: Path, fmt: str, frame: int, frames: int) -> str:
    """The YAML of data (validated) with the output beside the saved view, and how to use it."""
    pipeline = validate(data, "the saved view")
    plain = json.loads(pipeline.model_dump_json())  # paths as text, floats exactly
    plain["output"]["path"] = stem.name + _ends(fmt)[2]
    head = (
        f"# Saved by mfpipe view at frame {frame} of {frames}.\n"
        f"# mfpipe render {stem.name}.yaml  renders this view to {plain['output']['path']}\n"
    )
    return head + yaml.safe_dump(plain, sort_keys=False)


def save_view(
    folder: Path, fmt: str, image: np.ndarray, data: dict[str, Any], frame: int, frames: int
) -> list[Path]:
    """Write the image and its pipeline YAML under the next free name; the paths written."""
    if fmt not in FORMATS:
        raise ValueError(f"save format must be one of {', '.join(FORMATS)}, not {fmt!r}")
    stem = free_stem(folder, fmt)
    text = pipeline_text(data, stem, fmt, frame, frames)
    image_path = write_image(stem.with_name(stem.name + f".{fmt}"), image, {"frames": str(frame)})
    yaml_path = stem.with_name(stem.name + ".yaml")
    with yaml_path.open("x", encoding="utf-8") as handle:
        handle.write(text)
    return [image_path, yaml_path]
