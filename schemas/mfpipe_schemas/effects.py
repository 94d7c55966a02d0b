"""The effect stack: each effect is one entry of `effects`, discriminated by `type`."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from mfpipe_schemas.common import Colour, Strict
from mfpipe_schemas.kernel import CameraKernel, Kernel, SpiralKernel

MIN_MAP_SIZE = 16
"""The smallest shadow map a pipeline may ask for (texels a side)."""


class AntiAliasing(Strict):
    """Sub-pixel jitter of the projection per frame; converges to exact pixel-area coverage."""

    type: Literal["antialiasing"] = "antialiasing"
    enabled: bool = Field(True, description="False keeps the entry but plans no jitter.")
    kernel: CameraKernel = Field(
        default_factory=CameraKernel,
        description="Offsets in [-0.5, 0.5]^2 pixels, one per frame.",
    )


class DepthOfField(Strict):
    """Thin-lens depth of field by a view-space vertex offset scaled by depth (paper Sec. 4.3)."""

    type: Literal["depth_of_field"] = "depth_of_field"
    enabled: bool = Field(True, description="False keeps the entry but plans no lens offsets.")
    focal_distance: float | Literal["auto"] = Field(
        "auto",
        description="Distance of the sharp plane from the eye, world units; auto: eye to target.",
    )
    coc: float = Field(
        0.02,
        ge=0.0,
        le=1.0,
        description="Circle-of-confusion factor (dimensionless): lens radius divided by the focal "
        "distance. 0 disables the effect.",
    )
    kernel: CameraKernel = Field(
        default_factory=CameraKernel, description="Lens positions on the unit disc, one per frame."
    )


class SSAO(Strict):
    """Screen-space ambient occlusion of a world-space radius with the paper's interleaved
    spiral kernel: converged, the share of cosine-weighted directions open within the radius."""

    type: Literal["ssao"] = "ssao"
    enabled: bool = Field(True, description="False keeps the entry but plans no SSAO pass.")
    radius: Annotated[float, Field(gt=0.0)] | Literal["auto"] = Field(
        "auto",
        description="World-space radius of the occlusion hemisphere, world units: a direction "
        "is blocked by a surface nearer than this; auto: 4 % of the scene scale (the "
        "horizontal diagonal of the data, mfpipe.scale).",
    )
    intensity: float = Field(
        1.0,
        ge=0.0,
        description="Scale of the occlusion, ao = 1 - intensity x (blocked share), clamped to "
        "[0, 1] (dimensionless); 1 is calibrated ambient occlusion, as rays give it.",
    )
    bias: Annotated[float, Field(ge=0.0)] | Literal["auto"] = Field(
        "auto",
        description="Height above the tangent plane under which nothing occludes (against "
        "self-occlusion), world units; auto: 1 % of the radius.",
    )
    samples_per_frame: int = Field(
        8, ge=1, le=256, description="Spiral directions m taken in each frame (count)."
    )
    spiral_turns: float = Field(
        7.0, gt=0.0, description="Turns of the spiral over all m*n samples (count)."
    )
    kernel: SpiralKernel = Field(default_factory=SpiralKernel, description="Spiral order and seed.")


class SoftShadows(Strict):
    """One hard shadow map per frame from a light direction jittered inside the light's cone."""

    type: Literal["soft_shadows"] = "soft_shadows"
    enabled: bool = Field(True, description="False keeps the entry but plans no shadow map.")
    map_size: int = Field(
        2048, ge=MIN_MAP_SIZE, le=16384, description="Width and height of the shadow map, texels."
    )
    bias: Annotated[float, Field(ge=0.0)] | Literal["auto"] = Field(
        "auto",
        description="Constant depth offset against shadow acne, world units along the light "
        "(auto: 1e-4 of the scene's diameter, which the light's map spans in depth). "
        "Each pixel also gets 0.75 texel of its own depth slope to the light (tan of the angle "
        "between its normal and the light, capped at 89 degrees), so 0 already keeps flat "
        "faces clean at any angle; more hides specks at creases and lets light leak at every "
        "occluder's foot (a strip of bias x cos(elevation)).",
    )
    kernel: Kernel = Field(
        default_factory=Kernel,
        description="Positions on the light's disc (scaled by the light's angular radius).",
    )
    map_jitter: bool = Field(
        True,
        description="Shift the shadow map by a sub-texel offset per frame (the kernel's square "
        "form), so shadow edges converge to the exact shadow's coverage of a texel instead of "
        "keeping the map's staircase; false: the same texels in every frame.",
    )


class Fog(Strict):
    """Depth cueing: each surface blended towards the fog colour by its distance from the eye,
    exponentially: it keeps exp(-density * max(d - start, 0)) of its own colour."""

    type: Literal["fog"] = "fog"
    enabled: bool = Field(True, description="False keeps the entry but plans no fog.")
    color: Colour | None = Field(
        None, description="sRGB colour of the fog; none: the scene's background colour."
    )
    start: Annotated[float, Field(ge=0.0)] | Literal["auto"] = Field(
        "auto",
        description="Distance from the eye where the fog begins, world units; auto: the "
        "scene's nearest view depth.",
    )
    density: Annotated[float, Field(gt=0.0)] | Literal["auto"] = Field(
        "auto",
        description="Falloff beyond start, per world unit; auto: the farthest view depth of "
        "the scene is half fog.",
    )


Effect = Annotated[
    AntiAliasing | DepthOfField | SSAO | SoftShadows | Fog,
    Field(discriminator="type"),
]
"""One entry of the effect stack."""
