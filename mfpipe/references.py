"""Reference images to measure accuracy against, cached on disk by content hash.

* converged: the same pipeline with many frames (default 1024) in rgba32f, on the backend
  measured: what its multi-frame converges to, shadow-map and screen-space limits included;
* raytraced, the independent one (every effect rule's `reference`, mfpipe.effects): the
  pipeline ray-traced by mfpipe.raytrace, which shares no code with the rasterizers and
  evaluates each effect's limit by rays: exact pixel-box coverage (anti-aliasing), the thin
  lens (depth of field), the visibility of the light's disc (soft shadows; hard ones at radius
  0) and ambient occlusion of SSAO's radius, bias and intensity. One
  image serves every backend and any combination of effects. Where it and `converged` differ
  is what the rasterizers' approximations cost (shadow-map resolution and bias, SSAO's blind
  spots), besides the reference's own Monte Carlo noise (RAYTRACE sets its sample counts).

A reference is also made as a pair (`pair`): two renders with independent seeds, whose mean is
the reference and whose half difference estimates its own noise (the noise floor under which
an error cannot be ranked): for two independent estimates a, b of one limit with error s each,
(a + b) / 2 has error s / sqrt(2) and (a - b) / 2 has exactly that spread.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mfpipe import effects, raytrace
from mfpipe.imageio import read_image, write_image
from mfpipe.loader import load
from mfpipe.raytrace.settings import Settings
from mfpipe.scheduler import Renderer
from mfpipe_schemas import Pipeline

REFERENCE_FRAMES = 1024
RAYTRACE = raytrace.DEFAULT
"""Sample counts of the ray-traced reference (per pixel: 128 primary rays, 256 shadow and 512
occlusion rays where a face is hit)."""
VERSION = "7"
"""Bump when the renderers change in a way that changes references."""


def cache_dir() -> Path:
    """Where references are kept: $MFPIPE_CACHE or ~/.cache/mfpipe/references."""
    root = os.environ.get("MFPIPE_CACHE") or Path.home() / ".cache" / "mfpipe"
    return Path(root) / "references"


def _key(kind: str, pipeline: Pipeline, **extra: object) -> str:
    """Content hash of what determines the reference image."""
    text = json.dumps(
        {
            "kind": kind,
            "pipeline": pipeline.model_dump(mode="json", exclude={"output": {"path"}}),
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


def _render(data: dict | Pipeline, backend: str) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # n = 1 plans and format notes are expected here
        with Renderer(data, backend) as r:
            r.run()
            return r.image()


def reseeded(data: dict, offset: int) -> dict:
    """Pipeline data with the seed of every effect's kernel moved by offset (other samples of
    the same estimator; offset 0 gives the data back)."""
    if offset == 0:
        return data
    moved = [
        {**e, "kernel": {**e["kernel"], "seed": e["kernel"]["seed"] + offset}}
        if isinstance(e.get("kernel"), dict) and "seed" in e["kernel"]
        else e
        for e in data["effects"]
    ]
    return {**data, "effects": moved}


def converged(
    pipeline: Pipeline,
    backend: str,
    frames: int = REFERENCE_FRAMES,
    use_cache: bool = True,
    seed: int = 0,
) -> np.ndarray:
    """The pipeline accumulated over many frames in rgba32f (its kernel seeds moved by seed)."""
    if seed:
        pipeline = load(reseeded(pipeline.model_dump(), seed))
    data = pipeline.model_dump()
    data["frames"] = frames
    data["accumulation"] = {"format": "rgba32f", "rounding": "nearest", "seed": 0}
    return _cached(
        _key("converged", pipeline, backend=backend, frames=frames),
        lambda: _render(data, backend),
        use_cache,
    )


def raytraced(
    pipeline: Pipeline, settings: Settings = RAYTRACE, use_cache: bool = True
) -> np.ndarray:
    """The pipeline ray-traced with every effect it enables (mfpipe.raytrace), any backend."""
    return _cached(
        _key("raytraced", pipeline, **settings.describe()),
        lambda: raytrace.render(pipeline, settings).image,
        use_cache,
    )


INDEPENDENT = {"raytraced": raytraced}
"""The independent references, by the name effect rules give as their `reference`."""


def independent(
    pipeline: Pipeline, backend: str, use_cache: bool = True
) -> tuple[str, np.ndarray] | None:
    """(name, image) of the independent reference of the pipeline: the one every enabled
    effect's rule names; None where an effect has none (or they differ). The ray-traced
    reference is the same for every backend (backend is not read)."""
    names = {rule.reference for rule, _ in effects.enabled(pipeline)} or {"raytraced"}
    name = names.pop() if len(names) == 1 else None
    if name is None:
        return None
    return name, INDEPENDENT[name](pipeline, use_cache=use_cache)


@dataclass(frozen=True)
class Pair:
    """A reference made of two independent renders: their mean, and half their difference."""

    name: str
    image: np.ndarray
    """(a + b) / 2, float32: what rows are measured against."""
    noise: np.ndarray
    """(a - b) / 2, float32: its RMS over a region estimates the reference's own error there."""


def _pair(name: str, a: np.ndarray, b: np.ndarray) -> Pair:
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    return Pair(name, ((a + b) / 2).astype(np.float32), ((a - b) / 2).astype(np.float32))


def converged_pair(
    pipeline: Pipeline, backend: str, frames: int = REFERENCE_FRAMES, use_cache: bool = True
) -> Pair:
    """The converged reference of `frames` frames as two renders of frames / 2 (kernel seeds as
    written, and moved by 1): the same cost as one render of all the frames."""
    half = max(frames // 2, 1)
    renders = [converged(pipeline, backend, half, use_cache, seed) for seed in (0, 1)]
    return _pair("converged", *renders)


def independent_pair(pipeline: Pipeline, backend: str, use_cache: bool = True) -> Pair | None:
    """The independent reference (see independent) traced with two seeds; None where the
    pipeline has none."""
    first = independent(pipeline, backend, use_cache)
    if first is None:
        return None
    settings = dataclasses.replace(RAYTRACE, seed=RAYTRACE.seed + 1)
    second = INDEPENDENT[first[0]](pipeline, settings=settings, use_cache=use_cache)
    return _pair(first[0], first[1], second)
