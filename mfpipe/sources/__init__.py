"""Geometry sources: each scene layer type becomes triangles with per-face linear colours."""

from __future__ import annotations

from collections.abc import Callable

from ..schemas import BoxesLayer, MeshLayer
from .boxes import boxes_layer
from .mesh import mesh_layer
from .triangles import Triangles

BUILDERS: dict[type, Callable[..., Triangles]] = {
    BoxesLayer: boxes_layer,
    MeshLayer: mesh_layer,
}
"""Layer model -> builder; a new layer type registers its builder here."""


def build_layer(layer: object) -> Triangles:
    """Triangles of one scene layer (float64 world coordinates, linear colours)."""
    return BUILDERS[type(layer)](layer)


__all__ = ["BUILDERS", "Triangles", "build_layer"]
