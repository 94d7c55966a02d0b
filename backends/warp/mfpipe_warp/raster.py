"""Triangle rasterization as warp kernels: visibility buffer, resolve, the geometry pass.

The pipeline of one draw: ``triangles.setup`` (vertex stage, clipping and set-up; see there
for the llvmpipe rules it follows), a clear, ``rasterize`` (coverage and depth test into a
visibility buffer), then for the geometry pass ``resolve`` (G-buffer). Rules:

* Fill rule: a pixel centre exactly on an edge belongs to the triangle if the edge is a left
  edge (going down, dy < 0) or a bottom edge (horizontal, going right): GL's lower-left origin
  makes llvmpipe's top-left rule a bottom-left one in window coordinates.
* Depth test GREATER (reversed-Z) against a clear of 0.0, by one 64-bit atomic max per
  fragment with z > 0 of ``float_bits(z) << 32 | ~(face << 3 | piece)`` (z > 0, so the bits
  order as the floats do): the nearest fragment wins, and on equal depth the triangle drawn
  first, as in GL. The clear key is 0: depth 0, and ~ident = all ones, no triangle.
* Resolve: world position = (world / w plane) / (1 / w plane) at the pixel (llvmpipe's
  perspective-correct interpolation); the face's colour, and its normal: flat, or on a smooth
  face the corners' normals interpolated at that position.

On the CPU one thread draws every triangle piece into one row band (bands in parallel,
see context.Launcher); on CUDA one thread per piece and band of GPU_BAND rows, so that large
triangles (the ground) do not serialise.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import partial
from typing import Any, ClassVar

import numpy as np
import warp as wp

from mfpipe.contract import Frame, Plan, PreparedScene
from mfpipe_warp.context import Launcher, top_first
from mfpipe_warp.normals import surface_normal
from mfpipe_warp.scene_arrays import SceneArrays
from mfpipe_warp.triangles import (
    SUB_BITS,
    SUBPIXEL,
    Camera,
    Planes,
    ScreenTriangle,
    float_bits,
    fma,
)
from mfpipe_warp.triangles import setup as setup_kernel

wp.set_module_options({"enable_backward": False})

CLEAR_BITS = 0
"""The bits of depth 0.0: an empty pixel of a depth map."""
CLEAR_KEY_VALUE = 0
"""An empty pixel of the visibility buffer: depth 0.0, no triangle (~ident all ones)."""
CLEAR_KEY = wp.constant(wp.uint64(CLEAR_KEY_VALUE))
GPU_BAND = 32
"""Rows one CUDA thread rasterizes of one triangle piece."""
BANDS_PER_WORKER = 2
"""Row bands per CPU thread: a few, so that threads finish together; each scans every piece."""
ROOM = 1.25
"""Screen triangles allocated per scene triangle at first (grows when clipping makes more)."""

TRIANGLE_BYTES = 56 + 48
"""A ScreenTriangle and its Planes (warp structs), per triangle and raster."""


def triangle_bytes(scene: PreparedScene) -> int:
    """Bytes of one raster's screen triangles (with ROOM for the clipped ones)."""
    return int(scene.triangle_count * ROOM) * TRIANGLE_BYTES


@wp.func
def fill_rows(
    t: ScreenTriangle,
    ylo: int,
    yhi: int,
    width: int,
    origin: wp.vec2i,
    keys: wp.array(dtype=wp.uint64),
    depths: wp.array(dtype=wp.uint32),
    depth_only: int,
):
    """Depth-test one triangle piece's pixels in image rows ylo..yhi (inclusive) of a target
    whose pixel (0, 0) is image pixel origin: into keys (depth and triangle), or with
    depth_only into depths (the depth's bits: for a depth map the winner does not matter)."""
    xlo = t.box[0]
    xhi = t.box[1]
    one = wp.int64(SUBPIXEL)
    # edge i runs from vertex i to vertex i + 1; inside: E >= 0 after the fill-rule bias
    e_step = wp.vec3l()
    e_row = wp.vec3l()
    e_base = wp.vec3l()
    for i in range(3):
        j = (i + 1) % 3
        dx = wp.int64(t.x[j] - t.x[i])
        dy = wp.int64(t.y[j] - t.y[i])
        owned = dy < wp.int64(0) or (dy == wp.int64(0) and dx > wp.int64(0))
        bias = wp.int64(1)
        if owned:
            bias = wp.int64(0)
        e_step[i] = -dy * one
        e_row[i] = dx * one
        e_base[i] = -dx * wp.int64(t.y[i]) - dy * (wp.int64(xlo) * one - wp.int64(t.x[i])) - bias
    z0 = t.depth[0]
    dzdx = t.depth[1]
    dzdy = t.depth[2]
    ident = wp.uint64(~t.ident)
    zero = wp.int64(0)
    for y in range(ylo, yhi + 1):
        e = e_base + e_row * wp.int64(y)
        fy = float(y)
        row = (y - origin[1]) * width - origin[0]
        entered = wp.bool(False)
        for x in range(xlo, xhi + 1):
            if e[0] >= zero and e[1] >= zero and e[2] >= zero:
                entered = True
                z = wp.clamp(fma(dzdy, fy, fma(dzdx, float(x), z0)), 0.0, 1.0)
                if z > 0.0:
                    if depth_only != 0:
                        wp.atomic_max(depths, row + x, float_bits(z))
                    else:
                        key = (wp.uint64(float_bits(z)) << wp.uint64(32)) | ident
                        wp.atomic_max(keys, row + x, key)
            elif entered:
                break  # a row crosses a triangle in one span
            e = e + e_step


@wp.kernel
def rasterize(
    tris: wp.array(dtype=ScreenTriangle),
    slot0: int,
    width: int,
    origin: wp.vec2i,
    row0: int,
    band: int,
    row_end: int,
    keys: wp.array(dtype=wp.uint64),
    depths: wp.array(dtype=wp.uint32),
    depth_only: int,
):
    """CUDA: one thread per triangle piece and band of rows (see fill_rows)."""
    s, b = wp.tid()
    t = tris[slot0 + s]
    ylo = wp.max(t.box[2], row0 + b * band)
    yhi = wp.min(t.box[3], wp.min(row0 + (b + 1) * band, row_end) - 1)
    if ylo <= yhi:
        fill_rows(t, ylo, yhi, width, origin, keys, depths, depth_only)


@wp.kernel
def rasterize_band(
    tris: wp.array(dtype=ScreenTriangle),
    slot0: int,
    count: int,
    width: int,
    origin: wp.vec2i,
    row0: int,
    row_end: int,
    keys: wp.array(dtype=wp.uint64),
    depths: wp.array(dtype=wp.uint32),
    depth_only: int,
):
    """CPU: one thread draws the rows [row0, row_end) of every piece in turn (see fill_rows).

    A loop, not a thread per piece: most pieces miss a band, and on warp's CPU device a thread
    that only finds that costs more than the test in a loop. The depth test is a maximum, so
    the order of the pieces does not change the result."""
    for s in range(count):
        box = tris[slot0 + s].box
        ylo = wp.max(box[2], row0)
        yhi = wp.min(box[3], row_end - 1)
        if ylo <= yhi:
            fill_rows(tris[slot0 + s], ylo, yhi, width, origin, keys, depths, depth_only)


@wp.kernel
def resolve(
    keys: wp.array(dtype=wp.uint64),
    planes: wp.array(dtype=Planes),
    first: wp.array(dtype=wp.int32),
    normals: wp.array(dtype=wp.vec3),
    colors: wp.array(dtype=wp.vec3),
    smooth: wp.array(dtype=wp.int32),
    corners: wp.array(dtype=wp.vec3),
    corner_normals: wp.array(dtype=wp.vec3),
    width: int,
    origin: wp.vec2i,
    albedo: wp.array(dtype=wp.vec3),
    normal: wp.array(dtype=wp.vec3),
    position: wp.array(dtype=wp.vec4),
    start: int,
):
    """Visibility -> G-buffer: perspective-correct world position (w = 1 marks a covered
    pixel, 0 the background), normal (mfpipe_warp.normals) and colour (the depth stays in the
    keys); origin: the image pixel of the target's pixel (0, 0)."""
    i = wp.tid() + start
    key = keys[i]
    if key == CLEAR_KEY:
        albedo[i] = wp.vec3(0.0)
        normal[i] = wp.vec3(0.0)
        position[i] = wp.vec4(0.0)
        return
    ident = ~wp.uint32(key & wp.uint64(0xFFFFFFFF))
    face = int(ident >> wp.uint32(SUB_BITS))
    piece = int(ident & wp.uint32((1 << SUB_BITS) - 1))
    m = planes[first[face] + piece]
    y = i // width
    fx = float(i - y * width + origin[0])
    fy = float(y + origin[1])
    inv_w = 1.0 / fma(m[0, 2], fy, fma(m[0, 1], fx, m[0, 0]))
    p = wp.vec3(
        fma(m[1, 2], fy, fma(m[1, 1], fx, m[1, 0])) * inv_w,
        fma(m[2, 2], fy, fma(m[2, 1], fx, m[2, 0])) * inv_w,
        fma(m[3, 2], fy, fma(m[3, 1], fx, m[3, 0])) * inv_w,
    )
    position[i] = wp.vec4(p[0], p[1], p[2], 1.0)
    normal[i] = surface_normal(face, p, normals, smooth, corners, corner_normals)
    albedo[i] = colors[face]


def mat44(m: np.ndarray) -> wp.mat44:
    """A float64 4x4 matrix as a float32 warp matrix (row-major)."""
    return wp.mat44(*np.asarray(m, np.float32).ravel().tolist())


@dataclass
class Session:
    """The device of one open(), its launcher (CPU threads) and, once uploaded, the scene's
    arrays (what each pass implementation is made from)."""

    device: str
    launcher: Launcher
    uploaded: SceneArrays | None = None
    """The scene's arrays once uploaded."""

    @property
    def scene(self) -> SceneArrays:
        """The uploaded scene's arrays (a pass is made after the upload)."""
        if self.uploaded is None:
            raise RuntimeError("warp: a pass was made before the scene was uploaded")
        return self.uploaded

    @scene.setter
    def scene(self, arrays: SceneArrays) -> None:
        """Hold the arrays of the scene just uploaded."""
        self.uploaded = arrays


class Rasterizer:
    """A visibility buffer (or, depth_only, a depth map) of one target size and the
    per-triangle arrays that fill it."""

    def __init__(self, launcher: Launcher, corners: wp.array, size: tuple[int, int],
                 depth_only: bool = False) -> None:
        self.launcher = launcher
        self.window = (0, 0, *size)
        """(x, y, W, H): the buffer's pixels from (x, y) of a W x H image (Plan.window)."""
        self.device = launcher.device
        self.corners = corners
        self.faces = corners.shape[0] // 3
        self.size = size
        self.depth_only = depth_only
        width, height = size
        empty = (0,) if depth_only else (height * width,)
        self.keys = wp.empty(empty, dtype=wp.uint64, device=self.device)
        self.depths = wp.empty((height * width,) if depth_only else (0,), dtype=wp.uint32,
                               device=self.device)
        self.first = wp.zeros(self.faces, dtype=wp.int32, device=self.device)
        self.segments = launcher.bands(self.faces)
        self.counts = wp.zeros(len(self.segments), dtype=wp.int32, device=self.device)
        self._allocate(int(max(b - a for a, b in self.segments) * ROOM) + 64)

    def _allocate(self, capacity: int) -> None:
        """Room for capacity screen triangles per segment (and their resolve planes)."""
        self.capacity = capacity
        total = capacity * len(self.segments)
        self.tris = wp.empty(total, dtype=ScreenTriangle, device=self.device)
        self.planes = wp.empty(0 if self.depth_only else total, dtype=Planes, device=self.device)

    def draw(self, view: np.ndarray | None, proj: np.ndarray,
             lens_offset: np.ndarray | None = None, lens_focus: float = 0.0,
             clip_offset: np.ndarray | None = None) -> None:
        """Clear and fill the buffer with the scene seen through view and proj (view None:
        through proj alone, without offsets)."""
        zero = np.zeros(2, np.float32)
        camera = Camera()
        camera.view = mat44(np.eye(4) if view is None else view)
        camera.proj = mat44(proj)
        camera.lens_offset = wp.vec2(*(zero if lens_offset is None else lens_offset).astype(
            np.float32))
        camera.lens_focus = float(np.float32(lens_focus))
        camera.clip_offset = wp.vec2(*(zero if clip_offset is None else clip_offset).astype(
            np.float32))
        camera.plain = int(view is None)
        width, height = self.size
        ox, oy = self.window[:2]
        origin, launcher = wp.vec2i(ox, oy), self.launcher
        while True:
            self.counts.zero_()
            launcher.run(partial(self._setup, camera), len(self.segments))
            counts = self.counts.numpy()
            if counts.max() <= self.capacity:
                break
            self._allocate(2 * int(counts.max()))
        target, clear = ((self.depths, CLEAR_BITS) if self.depth_only
                         else (self.keys, CLEAR_KEY_VALUE))
        targets = [self.keys, self.depths, int(self.depth_only)]
        pieces = [(k * self.capacity, int(n)) for k, n in enumerate(counts) if n > 0]
        if launcher.cpu:
            def band(start: int, stop: int) -> None:
                target[start * width:stop * width].fill_(clear)  # each thread clears its rows
                for slot0, count in pieces:
                    wp.launch(rasterize_band, dim=1, inputs=[
                        self.tris, slot0, count, width, origin, start + oy, stop + oy, *targets],
                        device=self.device)

            launcher.run(band, height, per_worker=BANDS_PER_WORKER)
        else:
            target.fill_(clear)
            bands = (height + GPU_BAND - 1) // GPU_BAND
            for slot0, count in pieces:
                wp.launch(rasterize, dim=(count, bands), inputs=[
                    self.tris, slot0, width, origin, oy, GPU_BAND, oy + height, *targets],
                    device=self.device)

    def _setup(self, camera: Camera, first: int, last: int) -> None:
        """Transform, clip and set up the triangles of segments [first, last)."""
        width, height = self.size
        ox, oy, image_width, image_height = self.window  # target: the pixels drawn
        target = wp.vec4i(ox, ox + width - 1, oy, oy + height - 1)
        for k in range(first, last):
            a, b = self.segments[k]
            wp.launch(setup_kernel, dim=b - a, inputs=[
                camera, self.corners, image_width, image_height, target, self.tris, self.planes,
                self.counts, self.first, k, self.capacity, a], device=self.device)

    def depth(self) -> np.ndarray:
        """The window depth of every pixel (0.0 where empty), window rows, float32 (H, W)."""
        width, height = self.size
        if self.depth_only:
            bits = self.depths.numpy()
        else:
            bits = (self.keys.numpy() >> np.uint64(32)).astype(np.uint32)
        return bits.view(np.float32).reshape(height, width)


class GeometryPass:
    """G-buffer at the output size: albedo, normal, world position (w: coverage); the window
    depth is read from the visibility keys."""

    readable: ClassVar[frozenset[str]] = frozenset({"depth", "normal", "albedo", "position"})
    pass_name: ClassVar[str] = "geometry"
    kernels: ClassVar[tuple[str, ...]] = ("triangles", "raster")
    """The modules (of this backend) whose kernels the pass launches."""

    @staticmethod
    def memory(scene: PreparedScene, plan: Plan) -> int:
        """Bytes of the G-buffer (raster keys, normal, albedo, position), screen triangles."""
        return plan.size[0] * plan.size[1] * (8 + 12 + 12 + 16) + triangle_bytes(scene)

    def __init__(self, session: Session, scene: PreparedScene, plan: Plan,
                 passes: Mapping[str, Any]) -> None:
        self.launcher = launcher = session.launcher
        self.scene = session.scene
        self.size = size = plan.size
        self.raster = Rasterizer(launcher, self.scene.corners, size)
        width, height = size
        device = launcher.device
        self.albedo = wp.zeros(height * width, dtype=wp.vec3, device=device)
        self.normal = wp.zeros(height * width, dtype=wp.vec3, device=device)
        self.position = wp.zeros(height * width, dtype=wp.vec4, device=device)

    def run(self, plan: Plan, frame: Frame) -> None:
        """Rasterize with the frame's offsets, then resolve the visibility into the G-buffer."""
        camera = plan.camera
        focus = plan.uniforms["geometry"]["lens_focus"].value
        self.raster.window = plan.image
        self.raster.draw(camera.view, camera.proj, frame["lens_offset"], focus,
                         frame["clip_offset"])
        width, height = self.size
        self.launcher.pixels(resolve, height, width, [
            self.raster.keys, self.raster.planes, self.raster.first, self.scene.normals,
            self.scene.colors, self.scene.smooth.smooth, self.scene.corners,
            self.scene.smooth.corner_normals, width, wp.vec2i(*plan.image[:2]), self.albedo,
            self.normal, self.position])

    def image(self, array: wp.array, channels: int) -> np.ndarray:
        """A G-buffer array as (H, W) or (H, W, channels) float32, window rows."""
        width, height = self.size
        data = array.numpy().reshape(height, width, -1)[..., :channels]
        return data[..., 0] if channels == 1 else data

    def read(self, what: str) -> np.ndarray:
        """Window depth (H, W), or the world position, normal or albedo image (H, W, 3), top
        row first."""
        if what == "depth":
            return top_first(self.raster.depth())
        if what == "position":
            return top_first(self.image(self.position, 3))
        return top_first(self.image(self.normal if what == "normal" else self.albedo, 3))
