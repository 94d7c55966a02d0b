"""The output contract both backends honour: matrices, viewport, depth, shading, SSAO, rounding.

Everything here is computed on the CPU in float64 and handed to backends as float32. Each backend
implements the per-pixel formulas below in its own language (GLSL, warp); this module is the one
place they are written down, with numpy reference versions used by the tests.

World and view
    Right-handed, z up. View space looks down -z (OpenGL). ``clip = P @ V @ [p, 1]``.
Vertex stage (per intermediate frame i)
    ``v = V @ p``; the lens: ``v.xy += lens_offset_i * (v.z + lens_focus)``;
    ``c = P @ v``; the sub-pixel offset: ``c.xy += clip_offset_i * c.w`` (the camera's
    streams, jittered by depth of field and anti-aliasing).
Viewport and depth (reversed-Z)
    ``x_w = (x_ndc + 1) / 2 * W``, ``y_w = (y_ndc + 1) / 2 * H``, ``z_w = z_ndc``; pixel (x, y)
    is sampled at (x + 0.5, y + 0.5); window row 0 is the bottom row, images are returned top
    row first. Projections map the near plane to z_ndc = 1 and the far plane to 0 (GL's
    glClipControl(GL_LOWER_LEFT, GL_ZERO_TO_ONE): clipping keeps 0 <= z <= w). Depth test
    GREATER, clear 0.0: float32 depth then resolves about 2^-24 of the view depth d at any
    near, where GL's z_w = (z_ndc + 1) / 2 (far surfaces all next to 1) resolves 2^-24 d^2/near.
    Counter-clockwise triangles are front faces and back faces are culled; triangles are
    clipped against the near and far planes.
G-buffer (per pixel, from the nearest front face)
    albedo (linear RGB), normal n (world, unit), world position P, window depth z_w. n is the
    face normal, or on a smooth face the corners' normals interpolated at P, see
    :func:`interpolated_normal`.
Shading (``shade``)
    ``rgb = albedo * (ambient * ao + intensity * max(dot(n, l_i), 0) * s)``, alpha 1;
    ``l_i`` the unit light direction of frame i, ``s`` in {0, 1} the shadow test, ``ao`` in [0, 1].
    Background pixels get the background colour, alpha 1.
Shadow test
    ``q = L_i @ [P, 1]`` (orthographic, so q.w = 1), each row summed in the order
    ``((L[k,0] x + L[k,1] y) + L[k,2] z) + L[k,3]``, every operation rounded on its own;
    texel ``t = floor((q.xy + 1) * 0.5 * S)``; ``s = 1`` if t is outside the map or
    ``q.z + bias >= map[t]`` (the map holds the depth nearest the light, the largest), else 0.
    The bias follows the pixel's slope to the light: ``bias = b + k * tan``, with
    ``c = (n.x l.x + n.y l.y) + n.z l.z``, ``tan = min(sqrt(max(1 - c c, 0)) / c, tan_max)``
    (``tan_max`` where c <= 0), every operation rounded on its own; b is the user's bias
    (world units along the light) / 2r plus rounding room, ``k = 0.75 / S`` (0.75 texel of the
    receiver's own depth slope) and ``tan_max = tan(89 deg)``: see
    :func:`mfpipe.effects.soft_shadows.shadow_bias`.
SSAO (``ssao``), see :func:`ssao_reference`
    Ambient occlusion of a world-space radius along the frame's m spiral directions.
Accumulation
    ``w_i = float32(1 / (i + 1))``; frame 0 (w = 1) replaces: ``v = IF_0`` (and r = 0). rgba32f
    is compensated, see :func:`compensated_blend`: the multi-frame is acc plus a float32
    residual r that holds what rounding took from acc. rgba16f and rgba8 store
    ``v = acc_{i-1} + (IF_i - acc_{i-1}) * w_i`` (float32): rgba16f rounded to nearest even
    half; rgba8 as ``floor(v * 255 + 0.5) / 255`` (nearest) or ``floor(v * 255 + u) / 255``
    with ``u = noise_unit(x, y, i, seed)`` (stochastic), clamped to [0, 1].
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

SSAO_STEPS = 4
"""Points along each SSAO direction, at (k + 0.5) / SSAO_STEPS of the radius."""


def normalize(v: npt.ArrayLike) -> np.ndarray:
    """Unit vector of v (float64)."""
    vector = np.asarray(v, dtype=np.float64)
    return vector / np.linalg.norm(vector)


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> np.ndarray:
    """World-to-view matrix (4x4, float64) of a camera at eye looking at target.

    Batched: eye, target and up of shape (..., 3) broadcast to (..., 4, 4) matrices. Each is
    bit for bit what one camera alone gives: per matrix the same BLAS calls compute the
    lengths (dot, as np.linalg.norm of a vector) and the translation (gemv).
    """
    eye, target = np.asarray(eye, np.float64), np.asarray(target, np.float64)
    up = np.asarray(up, np.float64)
    shape = np.broadcast_shapes(eye.shape, target.shape, up.shape)
    eye, target, up = (np.broadcast_to(a, shape).reshape(-1, 3) for a in (eye, target, up))
    forward = _unit_rows(target - eye)
    side = np.cross(forward, up)
    flat = _row_norms(side) < 1e-12  # looking along up: pick any perpendicular
    if np.any(flat):
        other = np.where(np.abs(forward[flat, :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        side[flat] = np.cross(forward[flat], other)
    side = _unit_rows(side)
    true_up = np.cross(side, forward)
    m = np.zeros((len(eye), 4, 4))
    m[:, 0, :3], m[:, 1, :3], m[:, 2, :3] = side, true_up, -forward
    m[:, :3, 3] = np.matmul(-m[:, :3, :3], eye[:, :, None])[:, :, 0]
    m[:, 3, 3] = 1.0
    return m.reshape(*shape[:-1], 4, 4)


def _row_norms(v: np.ndarray) -> np.ndarray:
    """np.linalg.norm of each row of a (k, 3) array, as a single call computes it (BLAS dot)."""
    return np.sqrt(np.matmul(v[:, None, :], v[:, :, None])[:, 0, 0])


def _unit_rows(v: np.ndarray) -> np.ndarray:
    """normalize() of each row of a (k, 3) array."""
    return v / _row_norms(v)[:, None]


def perspective(fov_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """Reversed-Z perspective projection, float64: z_ndc = near (far - d) / (d (far - near))
    at view depth d, 1 on the near plane and 0 on the far one."""
    f = 1.0 / np.tan(np.radians(fov_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    m[2, 2] = near / (far - near)
    m[2, 3] = far * near / (far - near)
    m[3, 2] = -1.0
    return m


def orthographic(half_width: float, half_height: float, near: float, far: float) -> np.ndarray:
    """Reversed-Z orthographic projection of a view-space box, float64: z_ndc = (far - d) /
    (far - near) at view depth d, 1 on the near plane and 0 on the far one."""
    m = np.eye(4)
    m[0, 0] = 1.0 / half_width
    m[1, 1] = 1.0 / half_height
    m[2, 2] = 1.0 / (far - near)
    m[2, 3] = far / (far - near)
    return m


def window_depth(proj: np.ndarray, view_depth: np.ndarray) -> np.ndarray:
    """Window depth z_w = z_ndc of points at view depth d > 0 under projection proj (float64)."""
    d = np.asarray(view_depth, np.float64)
    return (proj[2, 2] * -d + proj[2, 3]) / (proj[3, 2] * -d + proj[3, 3])


def interpolated_normal(corners: np.ndarray, normals: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The normal of a smooth face at world point p, float32, as both backends compute it.

    corners and normals are (..., 3, 3): a, b, c and their unit normals; p is (..., 3). With
    ``e1 = b - a``, ``e2 = c - a``, ``q = p - a``, ``m = cross(e1, e2)``: barycentrics
    ``u = dot(cross(q, e2), m) / dot(m, m)``, ``v = dot(cross(e1, q), m) / dot(m, m)`` clamped
    to [0, 1], ``w = max(1 - u - v, 0)``; n = normalize(w n_a + u n_b + v n_c). P comes
    perspective-correct from the rasterizer, so this is the perspective-correct interpolation.
    """
    f = np.float32
    a, b, c = (np.asarray(corners[..., k, :], f) for k in range(3))
    e1, e2, q = b - a, c - a, np.asarray(p, f) - a
    m = np.cross(e1, e2)
    mm = np.sum(m * m, axis=-1)
    u = np.clip(np.sum(np.cross(q, e2) * m, axis=-1) / mm, 0, 1).astype(f)[..., None]
    v = np.clip(np.sum(np.cross(e1, q) * m, axis=-1) / mm, 0, 1).astype(f)[..., None]
    w = np.maximum(f(1) - u - v, f(0))
    n = w * normals[..., 0, :] + u * normals[..., 1, :] + v * normals[..., 2, :]
    return (n / np.sqrt(np.sum(n * n, axis=-1, keepdims=True))).astype(f)


def orthonormal_basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to axis and to each other (deterministic)."""
    axis = normalize(axis)
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    t1 = normalize(np.cross(helper, axis))
    return t1, np.cross(axis, t1)


def noise_base(frame: int, seed: int) -> int:
    """The per-frame part of the noise hash, ``(frame * 26699 + seed * 104729) mod 2^32``: the
    one value of noise_u32 that does not depend on the pixel (a uniform of the backends)."""
    return (frame * 26699 + seed * 104729) % (1 << 32)


def noise_u32(x: np.ndarray, y: np.ndarray, frame: int, seed: int) -> np.ndarray:
    """Integer hash of (pixel, frame, seed) shared by both backends (uint32 wrap-around).

    ``h = x * 1973 + y * 9277 + frame * 26699 + seed * 104729``, then Wang's hash:
    ``h = (h ^ 61) ^ (h >> 16); h *= 9; h ^= h >> 4; h *= 0x27d4eb2d; h ^= h >> 15``.
    """
    with np.errstate(over="ignore"):
        h = (
            np.asarray(x, np.uint32) * np.uint32(1973)
            + np.asarray(y, np.uint32) * np.uint32(9277)
            + np.uint32(noise_base(frame, seed))
        )
        h = (h ^ np.uint32(61)) ^ (h >> np.uint32(16))
        h = h * np.uint32(9)
        h = h ^ (h >> np.uint32(4))
        h = h * np.uint32(0x27D4EB2D)
        h = h ^ (h >> np.uint32(15))
    return h


def noise_unit(x: np.ndarray, y: np.ndarray, frame: int, seed: int) -> np.ndarray:
    """The hash as a float32 in [0, 1): ``(h >> 8) / 2^24`` (exact in float32)."""
    return (noise_u32(x, y, frame, seed) >> np.uint32(8)).astype(np.float32) / np.float32(1 << 24)


def ssao_degree(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Per-pixel rotation of the spiral, whole degrees: ``((3x ^ (y + x*y)) * 10) mod 360``."""
    with np.errstate(over="ignore"):
        xu, yu = np.asarray(x, np.uint32), np.asarray(y, np.uint32)
        h = ((np.uint32(3) * xu) ^ (yu + xu * yu)) * np.uint32(10)
    return (h % np.uint32(360)).astype(np.int64)


SSAO_DEGREES = np.arange(360, dtype=np.float32) * np.float32(np.pi / 180.0)
"""The 360 rotations of ssao_degree, in radians (float32)."""


def ssao_directions(samples: np.ndarray) -> np.ndarray:
    """(m, 360, 3) float32 tangent-frame directions (rho cos phi, rho sin phi, sqrt(1 - alpha))
    of each sample j = (angle, alpha) rotated by k degrees, phi = angle + k degrees and
    rho = sqrt(alpha): Malley's method lifts a point uniform on the unit disc to a
    cosine-distributed direction, the weighting of ray-traced ambient occlusion. The per-frame
    tables of the backends (the rotation takes only 360 values)."""
    f = np.float32
    phi = samples[:, :1].astype(f) + SSAO_DEGREES[None, :]
    alpha = samples[:, 1:2].astype(f)
    rho = np.sqrt(alpha)
    table = np.empty((len(samples), 360, 3), f)
    table[..., 0], table[..., 1] = rho * np.cos(phi), rho * np.sin(phi)
    table[..., 2] = np.sqrt(np.maximum(f(1.0) - alpha, f(0.0)))
    return table


def ssao_uniforms(
    view: np.ndarray, proj_scale: float, radius: float, bias: float, intensity: float
) -> dict[str, object]:
    """The per-frame SSAO values of the backends, float32 numbers as Python floats: view_x,
    view_y, view_z (rows 0 to 2 of the view matrix), proj_scale, step_length (radius / SSAO_STEPS:
    the points along a direction lie at (k + 0.5) step_length), radius, bias, intensity."""
    f32 = np.float32
    rows = {f"view_{axis}": tuple(view[k].astype(f32).tolist()) for k, axis in enumerate("xyz")}
    return {
        **rows,
        "proj_scale": float(f32(proj_scale)),
        "step_length": float(f32(radius / SSAO_STEPS)),
        "radius": float(f32(radius)),
        "bias": float(f32(bias)),
        "intensity": float(f32(intensity)),
    }


def _row(row: np.ndarray, p: np.ndarray) -> np.ndarray:
    """``((r0 p.x + r1 p.y) + r2 p.z) + r3`` of a matrix row over points (float32)."""
    return ((row[0] * p[..., 0] + row[1] * p[..., 1]) + row[2] * p[..., 2]) + row[3]


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(a.x b.x + a.y b.y) + a.z b.z`` over the last axis (float32)."""
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]) + a[..., 2] * b[..., 2]


def ssao_tangents(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The SSAO tangent frame of unit normals n (float32): ``t1 = normalize(e x n)``, e the z
    axis where |n.z| < 0.9, else the x axis (written out: (-n.y, n.x, 0) or (0, -n.z, n.y));
    ``t2 = n x t1``."""
    f = np.float32
    nx, ny, nz = n[..., 0], n[..., 1], n[..., 2]
    side = np.abs(nz) < f(0.9)
    e = np.stack([np.where(side, -ny, f(0)), np.where(side, nx, -nz), np.where(side, f(0), ny)], -1)
    t1 = e / np.sqrt(_dot(e, e))[..., None]
    t2 = np.stack(
        [ny * t1[..., 2] - nz * t1[..., 1], nz * t1[..., 0] - nx * t1[..., 2],
         nx * t1[..., 1] - ny * t1[..., 0]], -1)  # fmt: skip
    return t1.astype(f), t2.astype(f)


def _screen(u: dict, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Window x and y of points relative to the centre (``proj_scale * v / d``) and view depth d."""
    f = np.float32
    d = -_row(np.asarray(u["view_z"], f), p)
    scale = f(u["proj_scale"])
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        sx = scale * _row(np.asarray(u["view_x"], f), p) / d
        sy = scale * _row(np.asarray(u["view_y"], f), p) / d
    return sx, sy, d


def ssao_reference(
    position: np.ndarray,
    normal: np.ndarray,
    covered: np.ndarray,
    samples: np.ndarray,
    uniforms: dict,
) -> np.ndarray:
    """Ambient occlusion of every pixel over this frame's samples, the formula both backends
    implement (uniforms: ssao_uniforms' values).

    For pixel (x, y) with world position C, unit normal n and tangents t1, t2 (ssao_tangents):
    sample j's direction is ``w = (a t1 + b t2) + c n`` with (a, b, c) = ssao_directions at
    ssao_degree(x, y); the points ``X_k = C + ((k + 0.5) step) w``, k < SSAO_STEPS, march along
    w to the radius. X_k is occluded when it lies in front of the eye (d_X > 0), its pixel
    ``(x, y) + floor((s(X_k) - s(C)) + 0.5)`` (s: window position relative to the centre) is
    on screen and covered with surface point Q, and ``(k + 0.5) step c > bias`` (X_k rises
    above the bias), ``d_Q < d_X`` (Q hides X), ``d_X - d_Q < radius`` (X lies less than the
    radius behind that surface) and ``(Q - C).n > bias``. Direction j is blocked when any X_k
    is; ``ao = clamp(1 - (intensity * blocked) / m, 0, 1)``, background pixels 1: with
    intensity 1 the share of cosine-weighted directions open within the radius, what
    mfpipe.raytrace.ambient_occlusion computes by rays. Arrays are window-ordered (row 0 at the
    bottom), float32; returns (H, W) float32.
    """
    f = np.float32
    h, w = covered.shape
    ys, xs = np.mgrid[0:h, 0:w]
    table = ssao_directions(samples)[:, ssao_degree(xs, ys)]
    with np.errstate(invalid="ignore", divide="ignore"):  # background pixels have n = 0
        t1, t2 = ssao_tangents(normal)
    cx, cy, _ = _screen(uniforms, position)
    depth = -_row(np.asarray(uniforms["view_z"], f), position)
    blocked = np.zeros((h, w), f)
    for a, b, c in (table[j].transpose(2, 0, 1)[..., None] for j in range(len(samples))):
        direction = (a * t1 + b * t2) + c * normal
        hit = np.zeros((h, w), bool)
        for k in range(SSAO_STEPS):
            t = (f(k) + f(0.5)) * f(uniforms["step_length"])
            point = position + t * direction
            sx, sy, d = _screen(uniforms, point)
            qx = xs + np.floor((sx - cx) + f(0.5))
            qy = ys + np.floor((sy - cy) + f(0.5))
            inside = (d > 0) & (qx >= 0) & (qx < w) & (qy >= 0) & (qy < h)
            qxi = np.where(inside, qx, 0).astype(np.int64)
            qyi = np.where(inside, qy, 0).astype(np.int64)
            dq = depth[qyi, qxi]
            above = _dot(position[qyi, qxi] - position, normal)
            bias = f(uniforms["bias"])
            high = (t * c[..., 0] > bias) & (above > bias)
            hit |= high & inside & covered[qyi, qxi] & (dq < d) & (d - dq < f(uniforms["radius"]))
        blocked += hit
    ao = np.clip(f(1.0) - (f(uniforms["intensity"]) * blocked) / f(len(samples)), 0.0, 1.0)
    return np.where(covered, ao, f(1.0)).astype(f)


def quantize(values: np.ndarray, fmt: str) -> np.ndarray:
    """Round float32 values as the accumulation format stores them (nearest rounding)."""
    values = np.asarray(values, np.float32)
    if fmt == "rgba8":
        return (np.floor(np.clip(values, 0.0, 1.0) * 255.0 + 0.5) / 255.0).astype(np.float32)
    if fmt == "rgba16f":
        return values.astype(np.float16).astype(np.float32)
    return values


def compensated_blend(
    acc: np.ndarray, residual: np.ndarray, frame: np.ndarray, weight: float
) -> tuple[np.ndarray, np.ndarray]:
    """One rgba32f accumulation step, float32: the new (acc, residual), acc + r the running mean.

    ``y = r + ((IF - acc) - r) * w`` is the step of the mean acc + r; Knuth's TwoSum
    ``s = acc + y; t = s - acc; r' = (acc - (s - t)) + (y - t)`` keeps acc' + r' = acc + y
    exactly, so rounding no longer builds up over long runs (plain float32 drifts by up to
    2^-26 n). Every operation is rounded on its own (no fused multiply-add, no reordering).
    """
    f32 = np.float32
    acc, residual, frame = (np.asarray(a, f32) for a in (acc, residual, frame))
    w = f32(weight)
    if w == 1.0:
        return frame.copy(), np.zeros_like(frame)
    y = residual + ((frame - acc) - residual) * w
    s = acc + y
    t = s - acc
    return s, (acc - (s - t)) + (y - t)
