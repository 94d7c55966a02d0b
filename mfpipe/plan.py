"""Pipeline -> Plan: which passes exist, what each re-runs on, the frame count and the samples.

This is where "simulate only the effects a scene calls for" lives. A pass exists only if an
enabled effect needs it, and re-runs in frame i only if one of its per-frame inputs varies or a
pass it reads re-ran. Pure function of the pipeline and the prepared scene's bounds: no GPU.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from mfpipe import conventions as cv
from mfpipe.camera import camera_setup
from mfpipe.contract import FrameSamples, Pass, Plan, PreparedScene
from mfpipe.kernels import disc_kernel, spiral_kernel, square_kernel
from mfpipe.schemas import SSAO, AntiAliasing, DepthOfField, Pipeline, SoftShadows

PER_FRAME_INPUTS = ("ndc_offset", "coc", "light", "ssao")
"""Names of the per-frame sample streams (see FrameSamples)."""

STREAMS = {"aa": 0, "dof": 1, "light": 2}
"""Independent shuffle streams per jittered effect, so equal seeds never correlate effects."""

TYPICAL_DIFFERENCE = 0.1
"""A frame-to-frame difference (AA edge, penumbra, AO noise) the format must keep resolving."""

HALF_STEP = {"rgba8": 0.5 / 255.0, "rgba16f": 2.0**-12}
"""Half the storage step just below 1.0: an update smaller than this rounds away (nearest)."""


def resolvable_frames(fmt: str, rounding: str) -> int | None:
    """Frames after which a TYPICAL_DIFFERENCE update rounds away; None if it never does.

    With nearest rounding, frame i moves the mean by (IF - acc) / (i + 1), which is lost once it
    is not over half a storage step: the last frame count that resolves it is the largest n
    with TYPICAL_DIFFERENCE / n > HALF_STEP (rgba8: 0.1 / 51 is exactly half a step, a tie
    float32 rounding loses, so 50; rgba16f: 409). Stochastic rounding keeps the expected value
    and never stalls, and neither does rgba32f, whose residual keeps what rounding takes.
    """
    if rounding == "stochastic" or fmt == "rgba32f":
        return None
    return math.ceil(TYPICAL_DIFFERENCE / HALF_STEP[fmt] - 1e-9) - 1


LIGHT_BLOCK = 1 << 16
"""Light directions per batched look_at in _light_matrices."""


def _light_matrices(direction: np.ndarray, scene: PreparedScene) -> np.ndarray:
    """Orthographic light view-projection per direction, fitted to the scene's bounding sphere."""
    centre = scene.bounds.mean(axis=0)
    radius = max(0.5 * float(np.linalg.norm(scene.bounds[1] - scene.bounds[0])), 1e-6)
    proj = cv.orthographic(radius, radius, 0.0, 2.0 * radius)
    direction = np.asarray(direction, np.float64)
    out = np.empty((len(direction), 4, 4))
    for start in range(0, len(direction), LIGHT_BLOCK):  # blocks bound the temporaries
        d = direction[start : start + LIGHT_BLOCK]
        up = np.where(np.abs(d[:, 2:]) < 0.999, [0.0, 0.0, 1.0], [0.0, 1.0, 0.0])
        out[start : start + len(d)] = proj @ cv.look_at(centre + d * radius, centre, up)
    return out


SHADOW_SLOPE = 0.75
"""Texels of a horizontal receiver's own depth slope the shadow bias must cover (see below)."""
SHADOW_ROUNDING = 2.0**-16
"""Window-depth room for float32 rounding of the light transform (about 500 ulps at 0.5)."""
MIN_RECEIVER_ELEVATION = 2.0
"""Degrees; lights lower than this give a horizontal receiver under 3.5 % of their light."""


def _shadow_bias(bias: float, light_dir: np.ndarray, map_size: int, radius: float) -> float:
    """Shadow depth bias in window-depth units: the given one, or what keeps flat ground lit.

    The light's map spans 2 * radius in depth and in width (window depth = distance / 2r). Its
    up axis is world z, so a horizontal surface (the ground, roofs, flat cells) changes depth
    along the map's y axis only, by cot(elevation) per unit, and a lookup lands up to half a
    texel from the texel centre the map stored: the surface shadows itself (acne) unless the
    bias exceeds cot(elevation) / (2 * map_size) in window units, whatever the scene's scale.
    SHADOW_SLOPE = 0.75 texel keeps a margin for the lookup's rounding at texel borders.
    """
    given = bias / (2.0 * radius)
    up = light_dir[:, 2]
    lit = up > math.sin(math.radians(MIN_RECEIVER_ELEVATION))
    if not np.any(lit):
        return given
    cot = float(np.max(np.hypot(light_dir[lit, 0], light_dir[lit, 1]) / up[lit]))
    return max(given, SHADOW_SLOPE * cot / map_size + SHADOW_ROUNDING)


def make_plan(pipeline: Pipeline, scene: PreparedScene, frames: int | None = None) -> Plan:
    """Plan the passes and samples of a pipeline for a prepared scene (frames overrides n)."""
    requested = pipeline.frames if frames is None else frames
    if requested < 1:
        raise ValueError(f"frames must be >= 1, got {requested}")
    width, height = pipeline.output.size
    aa = pipeline.effect("antialiasing")
    dof = pipeline.effect("depth_of_field")
    ssao = pipeline.effect("ssao")
    shadows = pipeline.effect("soft_shadows")
    light = pipeline.scene.light
    notes: list[str] = list(scene.notes)

    varying: set[str] = set()
    if isinstance(aa, AntiAliasing):
        varying.add("ndc_offset")
    if isinstance(dof, DepthOfField) and dof.coc > 0.0:
        varying.add("coc")
    elif isinstance(dof, DepthOfField):
        notes.append("depth_of_field has coc = 0: no lens offsets are planned")
    if isinstance(shadows, SoftShadows) and light.angular_radius > 0.0:
        varying.add("light")
    if isinstance(ssao, SSAO):
        varying.add("ssao")
    n = requested if varying else 1
    if requested > 1 and not varying:
        message = f"nothing varies per frame: planning n = 1 instead of the {requested} asked for"
        warnings.warn(message, stacklevel=2)
        notes.append(message)
    if n == 1:
        varying.clear()
    limit = resolvable_frames(pipeline.accumulation.format, pipeline.accumulation.rounding)
    if limit is not None and n > limit:
        message = (
            f"{pipeline.accumulation.format} with {pipeline.accumulation.rounding} "
            f"rounding stops resolving a {TYPICAL_DIFFERENCE} difference after about "
            f"{limit} frames; frames beyond that add little (use rgba32f, or stochastic "
            f"rounding for rgba8)"
        )
        warnings.warn(message, stacklevel=2)
        notes.append(message)

    zeros2 = np.zeros((n, 2))
    ndc = zeros2
    if "ndc_offset" in varying:
        ndc = 2.0 * square_kernel(aa.kernel.type, n, aa.kernel.seed, aa.kernel.order, STREAMS["aa"])
        ndc = ndc / np.array([width, height], np.float64)
    coc = zeros2
    if "coc" in varying:
        lens = disc_kernel(dof.kernel.type, n, dof.kernel.seed, dof.kernel.order, STREAMS["dof"])
        coc = dof.coc * lens

    base = cv.normalize(light.direction)
    light_dir = np.tile(base, (n, 1))
    if "light" in varying:
        kernel = shadows.kernel
        disc = disc_kernel(kernel.type, n, kernel.seed, kernel.order, STREAMS["light"])
        t1, t2 = cv.orthonormal_basis(base)
        spread = math.tan(math.radians(light.angular_radius))
        tilted = base + spread * (disc[:, :1] * t1 + disc[:, 1:] * t2)
        light_dir = tilted / np.linalg.norm(tilted, axis=1, keepdims=True)

    ssao_samples = np.zeros((n, 0, 2))
    if isinstance(ssao, SSAO):
        ssao_samples = spiral_kernel(ssao.samples_per_frame, ssao.spiral_turns, n)
        if ssao.kernel.order == "sequential":  # frame i gets s(i*m + j) instead of s(j*n + i)
            flat = ssao_samples.transpose(1, 0, 2).reshape(-1, 2)
            ssao_samples = flat.reshape(n, ssao.samples_per_frame, 2)
        if ssao.kernel.seed:
            ssao_samples[..., 0] += np.random.default_rng(ssao.kernel.seed).uniform(0, 2 * np.pi)

    has_shadows = isinstance(shadows, SoftShadows)
    light_view_proj = (
        _light_matrices(light_dir, scene) if has_shadows else np.tile(np.eye(4), (n, 1, 1))
    )

    passes: list[Pass] = []
    if has_shadows:
        passes.append(
            Pass(
                "shadow",
                ("light",),
                (),
                ("shadow_map",),
                "depth from the light of this frame (orthographic)",
            )
        )
    passes.append(
        Pass(
            "geometry",
            ("ndc_offset", "coc"),
            (),
            ("albedo", "normal", "position", "depth"),
            "rasterize with the frame's NDC and lens offsets into the G-buffer",
        )
    )
    if isinstance(ssao, SSAO):
        passes.append(
            Pass(
                "ssao",
                ("ssao",),
                ("geometry",),
                ("ao",),
                "ambient obscurance with the frame's spiral slice",
            )
        )
    shade_reads = tuple(p.name for p in passes)
    passes.append(
        Pass(
            "shade",
            ("light",),
            shade_reads,
            ("frame",),
            "albedo * (ambient * ao + intensity * max(n.l, 0) * shadow)",
        )
    )
    passes.append(
        Pass(
            "accumulate",
            (),
            ("shade",),
            ("accumulated",),
            f"acc += (frame - acc) / (i + 1) in {pipeline.accumulation.format}"
            + (" (compensated)" if pipeline.accumulation.format == "rgba32f" else ""),
        )
    )

    radius = max(0.5 * float(np.linalg.norm(scene.bounds[1] - scene.bounds[0])), 1e-6)
    shadow_bias = 0.0
    if has_shadows:
        shadow_bias = _shadow_bias(shadows.bias, light_dir, shadows.map_size, radius)
        if shadow_bias > shadows.bias / (2.0 * radius):
            notes.append(
                f"soft_shadows bias {shadows.bias:g} is raised to {shadow_bias * 2 * radius:.3g} "
                f"world units: with {shadows.map_size} texels over this scene, lower would let "
                "flat ground shadow itself (acne)"
            )
    return Plan(
        size=(width, height),
        frames=n,
        passes=tuple(passes),
        varying=frozenset(varying),
        samples=FrameSamples(ndc, coc, light_dir, light_view_proj, ssao_samples),
        camera=camera_setup(pipeline, scene),
        accumulation_format=pipeline.accumulation.format,
        rounding=pipeline.accumulation.rounding,
        rounding_seed=pipeline.accumulation.seed,
        light_intensity=light.intensity,
        light_ambient=light.ambient,
        background=scene.background,
        shadow_map_size=shadows.map_size if has_shadows else 0,
        shadow_bias=shadow_bias,
        ssao_radius=ssao.radius if isinstance(ssao, SSAO) else 0.0,
        ssao_bias=ssao.bias if isinstance(ssao, SSAO) else 0.0,
        ssao_intensity=ssao.intensity if isinstance(ssao, SSAO) else 0.0,
        notes=tuple(notes),
    )
