"""Render a pipeline by ray tracing on warp's cpu device: one BVH, row bands on a thread pool.

The image follows the output convention of Renderer.image(): linear RGBA float32, top row
first, alpha 1. Same pipeline and Settings give the same image bit for bit (fixed tables and
hashes; bands write disjoint pixels, each pixel summed in one fixed order).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from itertools import pairwise

import numpy as np

from mfpipe import conventions as cv
from mfpipe.contract import PreparedScene
from mfpipe.loader import load
from mfpipe.prepare import prepare_scene
from mfpipe.raytrace import kernels
from mfpipe.raytrace.samples import kronecker
from mfpipe.raytrace.scene import ray_scene
from mfpipe.raytrace.settings import DEFAULT, Result, Settings
from mfpipe.raytrace.setup import Model, model
from mfpipe_schemas import Pipeline
from mfpipe_warp.context import warp

SURFACE_OFFSET = 1e-5
"""Secondary rays start this share of the scene's diagonal off the surface (float32 room)."""
BANDS_PER_WORKER = 4
"""Row bands per CPU thread (rows differ in cost: sky is cheap)."""


def _vec3(wp, v: np.ndarray):
    """A warp vec3 of a float64 vector (rounded to float32)."""
    return wp.vec3(*np.asarray(v, np.float32).tolist())


def _blend(wp, m: Model):
    """The kernel's Blend struct of a model (off without a distance blend)."""
    blend = kernels.Blend()
    blend.enabled = int(m.blend is not None)
    colour, factor, step = (
        (m.blend.colour, m.blend.factor, m.blend.step) if m.blend else (np.zeros(3), [1.0], 1.0)
    )
    blend.colour = _vec3(wp, colour)
    blend.factor = wp.array(np.asarray(factor, np.float32), dtype=float, device="cpu")
    blend.step = float(step)
    return blend


def _structs(wp, m: Model) -> tuple:
    """The kernel's Camera, Light and Occlusion structs of a model."""
    cam = kernels.Camera()
    view = m.camera.view
    cam.eye = _vec3(wp, m.camera.eye)
    cam.side, cam.up, cam.back = (_vec3(wp, view[k, :3]) for k in range(3))
    width, height = m.size
    tan_half = np.tan(np.radians(m.camera.fov) / 2.0)
    cam.tan_x, cam.tan_y = float(tan_half * width / height), float(tan_half)
    cam.width, cam.height = width, height
    cam.jitter = int(m.jitter)
    cam.focal, cam.lens_radius = float(m.focal_distance), float(m.lens_radius)
    light = kernels.Light()
    t1, t2 = cv.orthonormal_basis(m.light_axis)
    light.axis, light.t1, light.t2 = _vec3(wp, m.light_axis), _vec3(wp, t1), _vec3(wp, t2)
    light.spread, light.shadows = float(m.light_spread), int(m.shadows)
    light.intensity, light.ambient = float(m.intensity), float(m.ambient)
    occ = kernels.Occlusion()
    radius, bias, intensity = m.occlusion or (1.0, 0.0, 0.0)
    occ.enabled = int(m.occlusion is not None)
    occ.radius, occ.bias, occ.intensity = float(radius), float(bias), float(intensity)
    return cam, light, occ


def _tables(wp, m: Model, settings: Settings) -> tuple:
    """The R_2 sample tables: primary (sub-pixel and lens points), light disc, hemisphere."""
    light_count = settings.light_samples if m.shadows and m.light_spread > 0.0 else 1
    return (
        wp.array(kronecker(settings.rays, 2).astype(np.float32), dtype=wp.vec2, device="cpu"),
        wp.array(kronecker(light_count, 2).astype(np.float32), dtype=wp.vec2, device="cpu"),
        wp.array(kronecker(settings.ao_samples, 2).astype(np.float32), dtype=wp.vec2, device="cpu"),
    )


def trace_scene(scene: PreparedScene, m: Model, settings: Settings = DEFAULT) -> Result:
    """Ray-trace a prepared scene under a model (see mfpipe.raytrace.kernels)."""
    wp = warp()
    wp.load_module(kernels, device="cpu")  # once, before the threads launch it
    started = time.perf_counter()
    width, height = m.size
    rs = ray_scene(scene)
    cam, light, occ = _structs(wp, m)
    primary, light_table, ao_table = _tables(wp, m, settings)
    out = wp.zeros(width * height, dtype=wp.vec3, device="cpu")
    hits = wp.zeros(width * height, dtype=int, device="cpu")
    offset = SURFACE_OFFSET * rs.diagonal
    inputs = [
        rs.mesh.id,
        rs.normals,
        rs.smooth,
        rs.corner_normals,
        rs.colors,
        rs.twins,
        cam,
        light,
        occ,
        _blend(wp, m),
        primary,
        light_table,
        ao_table,
        _vec3(wp, m.background),
        offset,
        settings.seed,
    ]

    def band(rows: tuple[int, int]) -> None:
        wp.launch(
            kernels.trace,
            dim=(rows[1] - rows[0]) * width,
            inputs=[*inputs, rows[0] * width, out, hits],
            device="cpu",
        )

    workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
    pieces = max(1, min(height, workers * BANDS_PER_WORKER))
    edges = [height * k // pieces for k in range(pieces + 1)]
    with ThreadPoolExecutor(max(1, workers)) as pool:
        list(pool.map(band, [(a, b) for a, b in pairwise(edges) if b > a]))
    rgb = out.numpy().reshape(height, width, 3)
    seconds = time.perf_counter() - started
    secondary = light_table.shape[0] * int(light.shadows) + ao_table.shape[0] * occ.enabled
    rays = width * height * settings.rays + int(hits.numpy().sum(dtype=np.int64)) * secondary
    image = np.concatenate([rgb, np.ones((height, width, 1), np.float32)], axis=-1)
    return Result(np.ascontiguousarray(image[::-1], np.float32), rays, seconds)


def render(pipeline: Pipeline | dict | str, settings: Settings = DEFAULT) -> Result:
    """Ray-trace a pipeline (a Pipeline, its data or a file) with every effect it enables."""
    pipeline = load(pipeline)
    scene = prepare_scene(pipeline.scene)
    return trace_scene(scene, model(pipeline, scene), settings)
