"""The SSAO pass: ambient occlusion of the frame's spiral directions, one thread a pixel.

Exactly mfpipe.conventions.ssao_reference: for pixel (x, y) with world position C, normal n and
its tangents t1, t2, sample j's direction w = (a t1 + b t2) + c n, (a, b, c) from the host's
per-frame table of (sample, degree), degree = (3x ^ (y + x y)) * 10 mod 360 (uint32
arithmetic); the points X_k = C + ((k + 0.5) step) w, k < SSAO_STEPS, with (k + 0.5) step c >
bias, are occluded where their pixel (x, y) + floor((s(X) - s(C)) + 0.5) shows a surface point
Q with d_Q < d_X, d_X - d_Q < radius and (Q - C).n > bias; a direction is blocked when any of
its points is, and ao = clamp(1 - (intensity blocked) / m, 0, 1); background: ao = 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import warp as wp

from mfpipe.contract import Frame, Plan, PreparedScene
from mfpipe.conventions import SSAO_STEPS, ssao_directions
from mfpipe_warp.context import top_first
from mfpipe_warp.raster import Session
from mfpipe_warp.uniforms import value

wp.set_module_options({"enable_backward": False})

STEPS = wp.constant(SSAO_STEPS)


@wp.func
def row(r: wp.vec4, p: wp.vec3) -> float:
    """((r0 p.x + r1 p.y) + r2 p.z) + r3, the order of the reference."""
    return ((r[0] * p[0] + r[1] * p[1]) + r[2] * p[2]) + r[3]


@wp.func
def dot3(a: wp.vec3, b: wp.vec3) -> float:
    """(a.x b.x + a.y b.y) + a.z b.z, the order of the reference."""
    return (a[0] * b[0] + a[1] * b[1]) + a[2] * b[2]


@wp.func
def tangent(n: wp.vec3) -> wp.vec3:
    """t1 of conventions.ssao_tangents: normalize((-n.y, n.x, 0)) or normalize((0, -n.z, n.y))."""
    e = wp.vec3(0.0, -n[2], n[1])
    if wp.abs(n[2]) < 0.9:
        e = wp.vec3(-n[1], n[0], 0.0)
    length = wp.sqrt(dot3(e, e))
    return wp.vec3(e[0] / length, e[1] / length, e[2] / length)


@wp.func
def blocked(
    position: wp.array(dtype=wp.vec4),
    i: int,
    c: wp.vec3,
    n: wp.vec3,
    w: wp.vec3,
    up: float,
    limits: wp.vec4,
    centre: wp.vec2,
    view_x: wp.vec4,
    view_y: wp.vec4,
    view_z: wp.vec4,
    frame: wp.vec4,
    width: int,
) -> int:
    """1 where a point of direction w is occluded (frame: proj_scale, step, radius, bias)."""
    for k in range(STEPS):
        t = (float(k) + 0.5) * frame[1]
        if t * up > frame[3]:
            p = wp.vec3(c[0] + t * w[0], c[1] + t * w[1], c[2] + t * w[2])
            d = -row(view_z, p)
            qx = wp.floor((frame[0] * row(view_x, p) / d - centre[0]) + 0.5)
            qy = wp.floor((frame[0] * row(view_y, p) / d - centre[1]) + 0.5)
            across = qx >= limits[0] and qx < limits[1]
            if d > 0.0 and across and qy >= limits[2] and qy < limits[3]:
                q = position[i + int(qy) * width + int(qx)]
                s = wp.vec3(q[0], q[1], q[2])
                dq = -row(view_z, s)
                if q[3] != 0.0 and dq < d and d - dq < frame[2] and dot3(s - c, n) > frame[3]:
                    return 1
    return 0


@wp.kernel
def ssao(
    position: wp.array(dtype=wp.vec4),
    normal: wp.array(dtype=wp.vec3),
    width: int,
    height: int,
    view_x: wp.vec4,
    view_y: wp.vec4,
    origin_x: int, origin_y: int, image_width: int, image_height: int,  # the tile's window
    view_z: wp.vec4,
    frame: wp.vec4,
    intensity: float,
    directions: wp.array2d(dtype=wp.vec3),
    ao: wp.array(dtype=float),
    start: int,
):
    """Occlusion of one pixel from the G-buffer (see the module docstring), at image pixel
    (x + origin_x, y + origin_y): the rotation and the off-screen test are the image's."""
    i = wp.tid() + start
    centre = position[i]
    if centre[3] == 0.0:
        ao[i] = 1.0
        return
    y = i // width
    x = i - y * width
    c = wp.vec3(centre[0], centre[1], centre[2])
    n = normal[i]
    d = -row(view_z, c)
    screen = wp.vec2(frame[0] * row(view_x, c) / d, frame[0] * row(view_y, c) / d)
    t1 = tangent(n)
    t2 = wp.vec3(n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2],
                 n[0] * t1[1] - n[1] * t1[0])  # fmt: skip
    xi = x + origin_x
    yi = y + origin_y
    xu = wp.uint32(xi)
    yu = wp.uint32(yi)
    degree = int((((wp.uint32(3) * xu) ^ (yu + xu * yu)) * wp.uint32(10)) % wp.uint32(360))
    left = float(wp.max(-xi, -x))
    right = float(wp.min(image_width - xi, width - x))
    below = float(wp.max(-yi, -y))
    above = float(wp.min(image_height - yi, height - y))
    limits = wp.vec4(left, right, below, above)
    m = directions.shape[0]
    count = wp.int32(0)
    for j in range(m):
        abc = directions[j, degree]
        w = wp.vec3((abc[0] * t1[0] + abc[1] * t2[0]) + abc[2] * n[0],
                    (abc[0] * t1[1] + abc[1] * t2[1]) + abc[2] * n[1],
                    (abc[0] * t1[2] + abc[1] * t2[2]) + abc[2] * n[2])  # fmt: skip
        count += blocked(position, i, c, n, w, abc[2], limits, screen, view_x, view_y, view_z,
                         frame, width)  # fmt: skip
    ao[i] = wp.clamp(1.0 - (intensity * float(count)) / float(m), 0.0, 1.0)


class SSAOPass:
    """ao (H x W, float32) per conventions.ssao_reference."""

    readable: ClassVar[frozenset[str]] = frozenset({"ao"})
    pass_name: ClassVar[str] = "ssao"
    kernels: ClassVar[tuple[str, ...]] = ("ssao",)
    """The modules (of this backend) whose kernels the pass launches."""

    @staticmethod
    def memory(scene: PreparedScene, plan: Plan) -> int:
        """Bytes of the AO array."""
        return plan.size[0] * plan.size[1] * 4

    def __init__(self, session: Session, scene: PreparedScene, plan: Plan,
                 passes: Mapping[str, Any]) -> None:
        self.launcher = session.launcher
        self.geometry = passes["geometry"]
        self.size = width, height = plan.size
        samples = plan.samples["ssao"].shape[1]
        device = session.device
        self.ao = wp.ones(height * width, dtype=float, device=device)
        self.buffers = {"ao": self.ao}
        """The arrays of its writes that other passes read, by buffer name."""
        self.directions = wp.zeros((samples, 360), dtype=wp.vec3, device=device)

    def run(self, plan: Plan, frame: Frame) -> None:
        """Occlusion of every pixel with this frame's samples."""
        self.directions.assign(ssao_directions(frame["ssao"]))
        u = {name: value(given) for name, given in plan.uniforms[self.pass_name].items()}
        frame_values = wp.vec4(u["proj_scale"], u["step_length"], u["radius"], u["bias"])
        g = self.geometry
        width, height = self.size
        ox, oy, image_width, image_height = plan.image
        self.launcher.pixels(ssao, height, width, [
            g.position, g.normal, width, height, u["view_x"], u["view_y"], ox, oy, image_width,
            image_height, u["view_z"], frame_values, u["intensity"], self.directions, self.ao])

    def read(self, what: str) -> np.ndarray:
        """The occlusion (H, W), top row first."""
        return top_first(self.geometry.image(self.ao, 1))
