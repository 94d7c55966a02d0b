"""Geometry sources of a scene, one model per `type`; each becomes triangles with colours."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Discriminator, Field, Tag, model_validator

from .common import Colour, InputFile, Strict, Vec3

PositiveSize = Annotated[float, Field(ge=0.0)]


class Box(Strict):
    """One axis-aligned box standing on its footprint, z up."""

    x: float = Field(description="Minimum x of the footprint, world units.")
    y: float = Field(description="Minimum y of the footprint, world units.")
    width: PositiveSize = Field(description="Extent along x, world units.")
    depth: PositiveSize = Field(description="Extent along y, world units.")
    height: PositiveSize = Field(description="Extent along z, world units.")
    z: float = Field(0.0, description="Base elevation, world units.")
    color: Colour = Field((0.7, 0.7, 0.7), description="sRGB colour.")


class BoxColumns(Strict):
    """The same boxes as columns of equal length (compact for many boxes)."""

    x: list[float] = Field(description="Minimum x of each footprint, world units.")
    y: list[float] = Field(description="Minimum y of each footprint, world units.")
    width: list[PositiveSize] = Field(description="Extents along x, world units.")
    depth: list[PositiveSize] = Field(description="Extents along y, world units.")
    height: list[PositiveSize] = Field(description="Extents along z, world units.")
    z: list[float] | None = Field(None, description="Base elevations, world units (default 0).")
    color: list[Colour] | Colour = Field(
        (0.7, 0.7, 0.7), description="One sRGB colour per box, or one for all."
    )

    @model_validator(mode="after")
    def _equal_lengths(self) -> BoxColumns:
        lengths = {
            name: len(getattr(self, name))
            for name in ("x", "y", "width", "depth", "height", "z")
            if getattr(self, name) is not None
        }
        if isinstance(self.color, list):
            lengths["color"] = len(self.color)
        if len(set(lengths.values())) > 1:
            raise ValueError(f"columns differ in length: {lengths}")
        return self


class BoxesLayer(Strict):
    """Boxes given inline, as a list of records or as columns."""

    type: Literal["boxes"] = "boxes"
    boxes: Annotated[
        Annotated[list[Box], Tag("list[Box]")] | Annotated[BoxColumns, Tag("BoxColumns")],
        Discriminator(lambda v: "list[Box]" if isinstance(v, list) else "BoxColumns"),
    ] = Field(description="The boxes: a list of records, or columns of equal length.")

    @model_validator(mode="after")
    def _not_empty(self) -> BoxesLayer:
        count = len(self.boxes) if isinstance(self.boxes, list) else len(self.boxes.x)
        if count == 0:
            raise ValueError("a boxes layer needs at least one box")
        return self


class MeshLayer(Strict):
    """A triangle mesh from any file trimesh reads (OBJ, PLY, STL, GLB, OFF)."""

    type: Literal["mesh"] = "mesh"
    path: InputFile = Field(description="Mesh file, relative to the pipeline file's folder.")
    color: Colour = Field((0.7, 0.7, 0.7), description="sRGB colour of the whole mesh.")
    translate: Vec3 = Field((0.0, 0.0, 0.0), description="Offset after scaling, world units.")
    scale: float | Vec3 = Field(1.0, description="Scale factor(s) applied first (dimensionless).")
    up_axis: Literal["z", "y"] = Field("z", description="Which file axis is up (y for many OBJ).")


Layer = Annotated[BoxesLayer | MeshLayer, Field(discriminator="type")]
"""One geometry source; more `type`s (treemap, voronoi, extrude, generated) plug in here."""
