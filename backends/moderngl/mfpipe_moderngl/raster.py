"""The geometry pass: the triangle soup, rasterized with the frame's offsets into the G-buffer."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar

import moderngl
import numpy as np

from mfpipe import conventions as cv
from mfpipe.contract import Frame, Plan, PreparedScene
from mfpipe.errors import BackendUnavailable
from mfpipe_moderngl.context import Session, mat4, read_texture
from mfpipe_moderngl.members import uniform
from mfpipe_moderngl.tile_raster import TileRaster

# Fill rule, as Mesa llvmpipe 22.3 rasterizes into these framebuffers (measured with squares
# and fans whose edges pass exactly through pixel centres): a centre on an edge belongs to the
# triangle when the edge is a left edge (interior on its +x side) or a horizontal edge with
# the interior above it (+y, window coordinates with y up). In edge-function terms for a
# counter-clockwise triangle, edge a -> b owns its ties iff b.y < a.y or (b.y == a.y and
# b.x > a.x): D3D's top-left rule with window y read as pointing down. Shared edges of a fan
# are covered exactly once, without gaps.

MAX_FACES = (1 << 24) - 1
"""Face index + 1 is stored in a float32 channel, exact up to 2^24."""
SLOT = 8
"""Texels a smooth face's corners and corner normals take in the faces table (six used)."""
FACE_ROW_BITS = 12
"""The faces texture is 2^12 = 4096 texels wide (OpenGL 4.5 allows at least 16384), so shaders
find texel k at (k & 4095, k >> 12): integer division by a run-time width is scalar code on a
SIMD software rasterizer."""


def vertex_data(scene: PreparedScene) -> bytes:
    """The non-indexed vertex buffer: three float32 positions per face, uploaded once."""
    return np.ascontiguousarray(scene.positions, dtype=np.float32).tobytes()


def face_table(scene: PreparedScene, width: int) -> tuple[np.ndarray, tuple[int, int]]:
    """Per face k, texel 2k = (normal, 0) and 2k + 1 = (albedo, 0), in rows of `width` texels;
    a smooth face's six texels (corners a, b, c, then their normals) follow the 2F, eight to a
    slot so that none crosses a row, with their row + 1 in texel 2k's w and their column in
    texel 2k + 1's (see faces.glsl)."""
    count = scene.triangle_count
    texels = np.zeros((count, 2, 4), np.float32)
    texels[:, 0, :3] = scene.normals
    texels[:, 1, :3] = scene.colors
    smooth = np.flatnonzero(scene.smooth_faces)
    base = -(-2 * count // SLOT) * SLOT
    starts = base + SLOT * np.arange(len(smooth))
    texels[smooth, 0, 3] = starts // width + 1
    texels[smooth, 1, 3] = starts % width
    used = base + SLOT * len(smooth) if len(smooth) else 2 * count
    rows = -(-used // width)
    table = np.zeros((rows * width, 4), np.float32)
    table[: 2 * count] = texels.reshape(-1, 4)
    if len(smooth) and scene.corner_normals is not None:  # smooth faces have corner normals
        slots = np.zeros((len(smooth), SLOT, 4), np.float32)
        slots[:, :3, :3] = scene.positions[smooth]
        slots[:, 3:6, :3] = scene.corner_normals[smooth]
        table[base:used] = slots.reshape(-1, 4)
    return table, (width, rows)


def surface_normals(scene: PreparedScene, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The normal of each face (index, 0 off cover) at world points, as faces.glsl gives it."""
    normals = np.vstack([np.zeros((1, 3), np.float32), scene.normals])[faces]
    smooth = np.concatenate([[False], scene.smooth_faces])[faces]
    if smooth.any() and scene.corner_normals is not None:  # smooth faces have corner normals
        face = faces[smooth] - 1
        normals[smooth] = cv.interpolated_normal(
            scene.positions[face], scene.corner_normals[face], points[smooth]
        )
    return normals


def camera_uniforms(program: moderngl.Program, plan: Plan, frame: Frame) -> None:
    """The vertex stage's uniforms (geometry.vert.glsl) of the plan's camera and the frame."""
    uniform(program, "view").write(mat4(plan.camera.view))
    uniform(program, "proj").write(mat4(plan.camera.proj))
    uniform(program, "lens_offset").value = tuple(frame["lens_offset"].tolist())
    uniform(program, "lens_focus").value = plan.uniforms["geometry"]["lens_focus"].value
    uniform(program, "clip_offset").value = tuple(frame["clip_offset"].tolist())


class GeometryPass:
    """G-buffer at the output size: world position with w = face index + 1, float32 depth."""

    # Albedo and normal are per face: the G-buffer holds the face index and the faces texture
    # the values (the same float32 numbers, read with texelFetch). That keeps the pass at 20
    # bytes per pixel instead of 52, most of its cost on a software rasterizer.

    readable: ClassVar[frozenset[str]] = frozenset({"depth", "normal", "albedo", "position"})
    pass_name: ClassVar[str] = "geometry"

    @staticmethod
    def memory(scene: PreparedScene, plan: Plan) -> int:
        """Bytes per pixel of the position target and the float32 depth (a tile's: and the
        depth and winner images of tile_raster)."""
        return plan.size[0] * plan.size[1] * (16 + 4 + (8 if plan.window is not None else 0))

    def __init__(
        self, session: Session, scene: PreparedScene, plan: Plan, passes: Mapping[str, Any]
    ) -> None:
        res, size = session.res, plan.size
        if scene.triangle_count > MAX_FACES:
            raise BackendUnavailable(
                f"moderngl: {scene.triangle_count} triangles exceed the {MAX_FACES} this backend "
                "indexes exactly (float32 face index)"
            )
        self.ctx = res.ctx
        self.scene = scene
        self.colors = np.vstack([np.zeros((1, 3), np.float32), scene.colors])
        table, table_size = face_table(scene, 1 << FACE_ROW_BITS)
        session.limits.check("face table", table_size)
        self.faces = res.texture(table_size, 4, "f4")
        self.faces.write(table.tobytes())
        self.program = res.program("geometry.vert.glsl", "geometry.frag.glsl")
        self.vao = res.vertex_array(self.program, [(session.vertices, "3f", "in_position")])
        self.position = res.texture(size, 4, "f4")
        self.depth = res.depth_texture(size)
        self.framebuffer = res.framebuffer([self.position], self.depth)
        self.session = session
        self.tile: TileRaster | None = None
        """A tile's rasterization, made for the first tile drawn."""
        self.tiled = False
        """Whether the last frame drawn was a tile's."""

    def run(self, plan: Plan, frame: Frame) -> None:
        """Clear (colour 0, depth 0) and draw every triangle: depth GREATER (reversed-Z), back
        faces culled; a tile with the image's rasterization (tile_raster)."""
        self.framebuffer.use()
        self.framebuffer.clear(0.0, 0.0, 0.0, 0.0, depth=0.0)
        self.tiled = plan.window is not None
        if self.tiled:
            if self.tile is None:
                self.tile = TileRaster(self.session, plan.size)
            camera_uniforms(self.tile.program, plan, frame)
            self.tile.draw(plan, self.position)
            return
        camera_uniforms(self.program, plan, frame)
        self.ctx.viewport = (0, 0, *plan.size)
        self.ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        self.ctx.depth_func = ">"
        self.vao.render(moderngl.TRIANGLES)

    def read(self, what: str) -> np.ndarray:
        """Window depth (H, W), the (H, W, 3) world positions, or the (H, W, 3) normal or
        albedo image: from the face index and world position of the read-back positions (zeros
        off cover)."""
        if what == "depth" and self.tile is not None and self.tiled:
            return self.tile.depth()
        if what == "depth":
            return read_texture(self.depth)[..., 0]
        position = read_texture(self.position)
        if what == "position":
            return position[..., :3]
        index = position[..., 3].astype(np.int64)
        if what == "normal":
            return surface_normals(self.scene, index, position[..., :3])
        return self.colors[index]
