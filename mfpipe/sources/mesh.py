"""Triangle meshes from files, read with trimesh."""

from __future__ import annotations

import numpy as np

from ..errors import SceneError
from ..schemas import MeshLayer, srgb_to_linear
from .triangles import Triangles


def mesh_layer(layer: MeshLayer) -> Triangles:
    """The triangles of a `mesh` layer: the file's faces, scaled, turned z-up, translated."""
    import trimesh

    try:
        mesh = trimesh.load(layer.path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many kinds for unreadable files
        raise SceneError(
            f"mesh {layer.path}: cannot be read as a mesh; the file may be truncated or not in "
            f"the format its extension names (trimesh: {type(exc).__name__}: {exc})"
        ) from exc
    faces = np.asarray(getattr(mesh, "faces", np.empty((0, 3))), dtype=np.int64)
    vertices = np.asarray(getattr(mesh, "vertices", np.empty((0, 3))), dtype=np.float64)
    if faces.size == 0 or vertices.size == 0:
        raise SceneError(
            f"mesh {layer.path}: the file holds no triangles (truncated, or not a mesh)"
        )
    if not np.isfinite(vertices).all():
        raise SceneError(f"mesh {layer.path}: vertices contain NaN or infinity")
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise SceneError(f"mesh {layer.path}: face indices point outside the vertex list")
    vertices = vertices * np.broadcast_to(np.asarray(layer.scale, np.float64), (3,))
    if layer.up_axis == "y":
        vertices = np.column_stack([vertices[:, 0], -vertices[:, 2], vertices[:, 1]])
    vertices = vertices + np.asarray(layer.translate, np.float64)
    positions = vertices[faces]
    colors = np.tile(srgb_to_linear(layer.color), (len(faces), 1))
    return Triangles(positions, colors, 1)
