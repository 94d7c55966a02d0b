"""Geometry sources: each scene layer type becomes triangles with per-face linear colours."""

from __future__ import annotations

from collections.abc import Callable

from mfpipe.schemas import BoxesLayer, MeshLayer
from mfpipe.schemas.layers import ExtrudeLayer, GeneratedLayer, TreemapLayer, VoronoiLayer
from mfpipe.sources.boxes import boxes_layer
from mfpipe.sources.extrude import extrude_layer
from mfpipe.sources.generated import generated_layer
from mfpipe.sources.mesh import mesh_layer
from mfpipe.sources.notes import DataWarning
from mfpipe.sources.treemap import treemap_layer
from mfpipe.sources.triangles import Triangles
from mfpipe.sources.voronoi import voronoi_layer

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
