"""Geometry sources: each scene layer type becomes triangles with per-face linear colours."""

from __future__ import annotations

from collections.abc import Callable

from ..schemas import BoxesLayer, MeshLayer
from ..schemas.layers import ExtrudeLayer, GeneratedLayer, TreemapLayer, VoronoiLayer
from .boxes import boxes_layer
from .extrude import extrude_layer
from .generated import generated_layer
from .mesh import mesh_layer
from .notes import DataWarning
from .treemap import treemap_layer
from .triangles import Triangles
from .voronoi import voronoi_layer

BUILDERS: dict[type, Callable[..., Triangles]] = {
    BoxesLayer: boxes_layer,
    MeshLayer: mesh_layer,
    TreemapLayer: treemap_layer,
    VoronoiLayer: voronoi_layer,
    ExtrudeLayer: extrude_layer,
    GeneratedLayer: generated_layer,
}
"""Layer model -> builder; a new layer type registers its builder here."""


def build_layer(layer: object) -> Triangles:
    """Triangles of one scene layer (float64 world coordinates, linear colours)."""
    return BUILDERS[type(layer)](layer)


__all__ = ["BUILDERS", "DataWarning", "Triangles", "build_layer"]
