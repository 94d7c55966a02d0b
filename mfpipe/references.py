"""Reference images to measure accuracy against, cached on disk by content hash.

* converged: the same pipeline with many frames (default 1024) in rgba32f;
* independent ones, for an effect alone, named by its rule's `reference` (mfpipe.effects):
  supersampled (the anti-aliasing rule's): the unjittered frame at k x k the resolution,
  box-filtered down, which is the exact pixel-area coverage jittered accumulation converges to;
  thin_lens (the depth-of-field rule's): the camera itself moved over the lens disc with the
  focal plane held fixed, built as a per-frame camera matrix on the CPU (a different code path
  from the vertex-stage coc offset it checks).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from mfpipe import effects
from mfpipe.imageio import read_image, write_image
from mfpipe.kernels import disc_kernel
from mfpipe.scheduler import Renderer
from mfpipe.schemas import Pipeline

REFERENCE_FRAMES = 1024
SUPERSAMPLING = 8
VERSION = "6"
"""Bump when the renderers change in a way that changes references."""


def cache_dir() -> Path:
    """Where references are kept: $MFPIPE_CACHE or ~/.cache/mfpipe/references."""
    root = os.environ.get("MFPIPE_CACHE") or Path.home() / ".cache" / "mfpipe"
    return Path(root) / "references"


def _key(kind: str, pipeline: Pipeline, backend: str, **extra: object) -> str:
    """Content hash of what determines the reference image."""
    text = json.dumps(
        {
            "kind": kind,
            "pipeline": pipeline.model_dump(mode="json", exclude={"output": {"path"}}),
            "backend": backend,
            "version": VERSION,
            **extra,
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _cached(key: str, make, use_cache: bool) -> np.ndarray:
    """The image cached under key, made (and stored) on a miss."""
    path = cache_dir() / f"{key}.exr"
    if use_cache and path.exists():
        return read_image(path)[0]
    image = make()
    if use_cache:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_image(path, image, {"reference": key})
    return image


def _without(pipeline: Pipeline, kind: str) -> dict:
    """The pipeline as data with the effect of this type removed."""
    data = pipeline.model_dump()
    data["effects"] = [e for e in data["effects"] if e["type"] != kind]
    return data


def _alone(pipeline: Pipeline, reference: str) -> Any:
    """The one effect that varies per frame, if its rule's independent reference is this one."""
    varying = effects.varying(pipeline)
    if len(varying) != 1 or varying[0][0].reference != reference:
        raise ValueError(f"the {reference} reference is for its effect alone")
    return varying[0][1]


def _render(data: dict | Pipeline, backend: str) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # n = 1 plans and format notes are expected here
        with Renderer(data, backend) as r:
            r.run()
            return r.image()


def converged(
    pipeline: Pipeline, backend: str, frames: int = REFERENCE_FRAMES, use_cache: bool = True
) -> np.ndarray:
    """The pipeline accumulated over many frames in rgba32f."""
    data = pipeline.model_dump()
    data["frames"] = frames
    data["accumulation"] = {"format": "rgba32f", "rounding": "nearest", "seed": 0}
    return _cached(
        _key("converged", pipeline, backend, frames=frames),
        lambda: _render(data, backend),
        use_cache,
    )


def supersampled(
    pipeline: Pipeline, backend: str, factor: int = SUPERSAMPLING, use_cache: bool = True
) -> np.ndarray:
    """The pipeline without anti-aliasing at factor x the size, box-downsampled."""
    effect = _alone(pipeline, "supersampled")
    width, height = pipeline.output.size
    data = _without(pipeline, effect.type)
    data["output"]["size"] = [width * factor, height * factor]
    data["frames"] = 1

    def make() -> np.ndarray:
        big = _render(data, backend)
        return big.reshape(height, factor, width, factor, 4).mean(axis=(1, 3), dtype=np.float64)

    return _cached(_key("supersampled", pipeline, backend, factor=factor), make, use_cache)


def lens_view(view: np.ndarray, lens: np.ndarray, focal_distance: float) -> np.ndarray:
    """View matrix of a camera moved by lens (view-space x, y) that keeps the focal plane fixed.

    ``T`` moves the eye by -lens; the shear ``S`` (x += lens_x / f * z) re-aims every ray so
    points at view depth f land where they did: ``S @ T @ view`` (float64).
    """
    t = np.eye(4)
    t[:2, 3] = lens
    s = np.eye(4)
    s[:2, 2] = lens / focal_distance
    return s @ t @ view


def thin_lens(
    pipeline: Pipeline, backend: str, samples: int = REFERENCE_FRAMES, use_cache: bool = True
) -> np.ndarray:
    """Depth of field by moving the camera over the lens disc (golden-angle lens samples)."""
    dof = _alone(pipeline, "thin_lens")
    data = _without(pipeline, dof.type)
    data["frames"] = 1
    data["accumulation"] = {"format": "rgba32f", "rounding": "nearest", "seed": 0}

    def make() -> np.ndarray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Renderer(data, backend) as r:
                camera = r.plan.camera
                focal = (
                    camera.focal_distance if dof.focal_distance == "auto" else dof.focal_distance
                )
                radius = dof.coc * focal
                frame = r.plan.samples.frame(0)
                passes = r.plan.dirty(0)
                for k, point in enumerate(disc_kernel("golden_angle", samples)):
                    view = lens_view(camera.view, radius * point, focal)
                    r.backend.update(
                        dataclasses.replace(r.plan, camera=dataclasses.replace(camera, view=view))
                    )
                    r.backend.render(dataclasses.replace(frame, index=k), passes)
                    r.backend.accumulate(1.0 / (k + 1))
                return r.image()

    return _cached(_key("thin_lens", pipeline, backend, samples=samples), make, use_cache)


INDEPENDENT = {"supersampled": supersampled, "thin_lens": thin_lens}
"""The independent references, by the name an effect rule gives as its `reference`."""


def independent(
    pipeline: Pipeline, backend: str, use_cache: bool = True
) -> tuple[str, np.ndarray] | None:
    """(name, image) of the independent reference of a single-effect pipeline, where one exists."""
    varying = effects.varying(pipeline)
    if len(varying) != 1 or varying[0][0].reference is None:
        return None
    name = varying[0][0].reference
    return name, INDEPENDENT[name](pipeline, backend, use_cache=use_cache)
