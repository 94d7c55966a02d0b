"""The SSAO pass: Alchemy ambient obscurance of the frame's spiral samples, one thread a pixel.

Exactly mfpipe.conventions.ssao_reference, for pixel (x, y) with world position C, normal n and
view depth d = -(V [C, 1]).z:
  r_px = radius * proj_scale / d;  phi_j = a_j + rotation(x, y),
  rotation = ((3x ^ (y + x y)) * 10 mod 360) degrees (uint32 arithmetic);
  sample pixel (x, y) + floor(alpha_j r_px (cos phi_j, sin phi_j) + 0.5), off screen or
  background: 0;  v = Q - C;
  o_j = max(1 - v.v / r^2, 0)^3 max(v.n - bias, 0) / sqrt(v.v + eps r^2);
  ao = clamp(1 - intensity sum_j o_j / m, 0, 1); background: ao = 1.
The rotation takes only 360 values, so cos phi and sin phi come from a per-frame table of
(sample, degree), computed on the host in float32 as the reference computes them. v.v is summed
as (y y + z z) + x x, the order llvmpipe's shader compiler gives it (measured), so that both
backends agree to the bit wherever their cosines do.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import warp as wp

from mfpipe.contract import Frame, Plan, PreparedScene
from mfpipe.conventions import ssao_directions
from mfpipe_warp.context import top_first
from mfpipe_warp.raster import Session
from mfpipe_warp.uniforms import value

wp.set_module_options({"enable_backward": False})


@wp.kernel
def ssao(
    position: wp.array(dtype=wp.vec4),
    normal: wp.array(dtype=wp.vec3),
    width: int,
    height: int,
    origin_x: int, origin_y: int, image_width: int, image_height: int,  # the tile's window
    view_z: wp.vec4,
    radius_scale: float,
    radius2: float,
    epsilon2: float,
    bias: float,
    intensity: float,
    cos_table: wp.array2d(dtype=float),
    sin_table: wp.array2d(dtype=float),
    alpha: wp.array(dtype=float),
    ao: wp.array(dtype=float),
    start: int,
):
    """Obscurance of one pixel from the G-buffer (see the module docstring), at image pixel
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
    d = -(view_z[0] * c[0] + view_z[1] * c[1] + view_z[2] * c[2] + view_z[3])
    r_px = radius_scale / wp.max(d, 1e-30)
    xi = x + origin_x
    yi = y + origin_y
    xu = wp.uint32(xi)
    yu = wp.uint32(yi)
    degree = int((((wp.uint32(3) * xu) ^ (yu + xu * yu)) * wp.uint32(10)) % wp.uint32(360))
    m = alpha.shape[0]
    left = float(wp.max(-xi, -x))
    right = float(wp.min(image_width - xi, width - x))
    below = float(wp.max(-yi, -y))
    above = float(wp.min(image_height - yi, height - y))
    total = wp.float32(0.0)
    for j in range(m):
        reach = alpha[j] * r_px
        dx = wp.floor(reach * cos_table[j, degree] + 0.5)
        dy = wp.floor(reach * sin_table[j, degree] + 0.5)
        if dx < left or dx >= right or dy < below or dy >= above:
            continue
        q = position[i + int(dy) * width + int(dx)]
        if q[3] == 0.0:
            continue
        v = wp.vec3(q[0] - c[0], q[1] - c[1], q[2] - c[2])
        vn = wp.dot(v, n) - bias
        vv = (v[1] * v[1] + v[2] * v[2]) + v[0] * v[0]  # llvmpipe's order for v.v
        if vn <= 0.0 or vv >= radius2:
            continue  # the term is exactly 0 (adding it would not change the total)
        falloff = 1.0 - vv / radius2
        total += falloff * falloff * falloff * vn / wp.sqrt(vv + epsilon2)
    ao[i] = wp.clamp(1.0 - intensity * total / float(m), 0.0, 1.0)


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
        self.cos_table = wp.zeros((samples, 360), dtype=float, device=device)
        self.sin_table = wp.zeros((samples, 360), dtype=float, device=device)
        self.alpha = wp.zeros(samples, dtype=float, device=device)

    def run(self, plan: Plan, frame: Frame) -> None:
        """Obscurance of every pixel with this frame's samples."""
        cos_table, sin_table = ssao_directions(frame["ssao"])
        self.cos_table.assign(cos_table)
        self.sin_table.assign(sin_table)
        self.alpha.assign(np.ascontiguousarray(frame["ssao"][:, 1], np.float32))
        u = {name: value(given) for name, given in plan.uniforms[self.pass_name].items()}
        g = self.geometry
        width, height = self.size
        ox, oy, image_width, image_height = plan.image
        self.launcher.pixels(ssao, height, width, [
            g.position, g.normal, width, height, ox, oy, image_width, image_height,
            u["view_z"], u["radius_scale"], u["radius2"], u["epsilon2"], u["bias"],
            u["intensity"], self.cos_table, self.sin_table, self.alpha, self.ao])

    def read(self, what: str) -> np.ndarray:
        """The obscurance (H, W), top row first."""
        return top_first(self.geometry.image(self.ao, 1))
