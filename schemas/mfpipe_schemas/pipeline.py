"""The top-level pipeline: scene, effects, frames, accumulation, output, backends, agreement."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, field_validator, model_validator
from pydantic_core import PydanticCustomError

from mfpipe_schemas.common import OutputPath, Strict, parse_pair
from mfpipe_schemas.effects import Effect
from mfpipe_schemas.scene import Scene

MAX_SIZE = 32768
"""Largest output side in pixels (beyond MAX_TARGET the image is rendered in tiles)."""
MAX_TARGET = 16384
"""Largest side of one render target: of an untiled image, of a tile and its guard band."""
MIN_TILE = 16
"""Smallest tile side in pixels."""
MAX_FRAMES = 1 << 20
"""Largest multi-frame number n."""


class Accumulation(Strict):
    """The accumulation buffer's storage format and how values are rounded into it."""

    format: Literal["rgba8", "rgba16f", "rgba32f"] = Field(
        "rgba32f",
        description="Storage of the multi-frame: 8-bit unorm, half, or single float with a "
        "float32 rounding residual (compensated: no drift over long runs).",
    )
    rounding: Literal["nearest", "stochastic"] = Field(
        "nearest",
        description="nearest: round to the closest step; stochastic (rgba8 only): round up with "
        "probability equal to the fraction, which keeps the 8-bit mean unbiased.",
    )
    seed: int = Field(0, ge=0, description="Seed of the stochastic-rounding noise.")

    @model_validator(mode="after")
    def _stochastic_needs_rgba8(self) -> Accumulation:
        if self.rounding == "stochastic" and self.format != "rgba8":
            raise ValueError("stochastic rounding applies to format rgba8 only")
        return self


def _tile_pair(value: object) -> object:
    """auto and none as they are, 'WxH' as a pair (parse_pair)."""
    return value if value in ("auto", "none") else parse_pair(value)


class Output(Strict):
    """The image to write and its size."""

    size: Annotated[
        tuple[Annotated[int, Field(ge=1, le=MAX_SIZE)], Annotated[int, Field(ge=1, le=MAX_SIZE)]],
        BeforeValidator(parse_pair),
    ] = Field((960, 540), description="[width, height] in pixels, or 'WIDTHxHEIGHT'.")
    path: OutputPath = Field(
        "render.png",
        validate_default=True,
        description="Output file, relative to the pipeline file's folder; the extension picks "
        "the format: .png (8-bit sRGB), .exr (linear float), .tif (16-bit sRGB).",
    )
    tile: Annotated[
        Literal["auto", "none"]
        | tuple[
            Annotated[int, Field(ge=MIN_TILE, le=MAX_TARGET)],
            Annotated[int, Field(ge=MIN_TILE, le=MAX_TARGET)],
        ],
        BeforeValidator(_tile_pair),
    ] = Field(
        "auto",
        description="Render the image in tiles of [width, height] pixels (or 'WxH'), each "
        "through its window of the one camera and streamed into the file, so memory holds a "
        "tile, not the image; auto: tiles only when the untiled buffers would not fit the "
        "backend's memory (or a side is over 16384), else untiled; none: never tiled.",
    )
    legend: Literal["none", "right", "bottom", "file"] = Field(
        "none",
        description="Where the legend of the layers' colour and height mappings goes: none; "
        "right or bottom of the rendered image, in the same file (the image grows, the render "
        "keeps its pixels); file: NAME.legend.png beside the output. The plan and the image "
        "metadata (key legend, JSON) list it in any case.",
    )


class Agreement(Strict):
    """Tolerances for comparing two backends' multi-frames (linear RGB, per channel).

    Defaults: measured moderngl/llvmpipe vs warp-cpu agreement (bit-exact on the test scenes;
    at most 6e-6 mean and 0.00 % of pixels over 0.02 at 1280x720) with a wide margin.
    """

    pixel: float = Field(
        0.02, gt=0.0, description="A pixel differs when a channel differs by more than this."
    )
    max_share: float = Field(
        0.001, ge=0.0, le=1.0, description="Largest allowed share of differing pixels (0..1)."
    )
    mean_abs: float = Field(
        1e-4, ge=0.0, description="Largest allowed mean absolute difference (0..1)."
    )
    check: Literal["off", "final", "checkpoints"] = Field(
        "off",
        description="Check agreement inside `mfpipe render` and mfpipe.render: off; final (the "
        "multi-frame written); checkpoints (after each frame count in checkpoints, and the "
        "last). The run renders the same frames on a second backend, which roughly doubles it.",
    )

    @field_validator("check", mode="before")
    @classmethod
    def _yaml_off(cls, value: object) -> object:
        """YAML 1.1 reads a bare `off` as false: take it for "off"."""
        return "off" if value is False else value

    checkpoints: list[Annotated[int, Field(ge=1, le=MAX_FRAMES)]] = Field(
        [1, 16],
        min_length=1,
        description="Frame counts compared with check: checkpoints (those over n are skipped; "
        "ignored otherwise).",
    )

    def within(self, share_over: float, mean_abs: float) -> bool:
        """Whether two images with these figures agree: share of differing pixels and mean
        absolute difference both at most their tolerance (mfpipe compare and checks in a run)."""
        return share_over <= self.max_share and mean_abs <= self.mean_abs


class Convergence(Strict):
    """When `frames: auto` stops: the first check at which the error estimated from the frames
    themselves is under target_error (see mfpipe.convergence), or at max_frames."""

    target_error: float = Field(
        0.003,
        gt=0.0,
        lt=1.0,
        description="Estimated RMSE (linear RGB, 0..1) of the multi-frame against its converged "
        "limit at which to stop.",
    )
    max_frames: int = Field(
        512,
        ge=2,
        le=MAX_FRAMES,
        description="Cap on the frames; the kernels are built for this n, so an early stop "
        "is a prefix of it.",
    )
    min_frames: int = Field(
        16,
        ge=2,
        le=MAX_FRAMES,
        description="Frames before the first check (fewer give the estimate too few samples).",
    )
    check_every: int = Field(
        8,
        ge=2,
        le=MAX_FRAMES,
        multiple_of=2,
        description="Frames between checks (even: each check splits the frames into two "
        "equal halves).",
    )

    @model_validator(mode="after")
    def _min_below_max(self) -> Convergence:
        if self.min_frames > self.max_frames:
            raise ValueError(
                f"min_frames ({self.min_frames}) must not exceed max_frames ({self.max_frames})"
            )
        return self


class Pipeline(Strict):
    """A whole progressive-rendering pipeline, as written in a YAML or JSON file."""

    scene: Scene = Field(description="What is drawn, seen from where, lit how.")
    effects: list[Effect] = Field(
        default_factory=list, description="The effect stack; only these effects are simulated."
    )
    frames: int | Literal["auto"] = Field(
        64,
        union_mode="left_to_right",
        description="Multi-frame number n: intermediate frames to accumulate; auto: stop when "
        "the error estimated from the frames is under convergence.target_error.",
        json_schema_extra={
            "anyOf": [
                {"type": "integer", "minimum": 1, "maximum": MAX_FRAMES},
                {"const": "auto", "type": "string"},
            ]
        },
    )
    convergence: Convergence = Field(
        default_factory=Convergence,
        description="When frames: auto stops (ignored with a frame number).",
    )
    accumulation: Accumulation = Field(
        default_factory=Accumulation, description="Accumulation buffer format and rounding."
    )
    output: Output = Field(default_factory=Output, description="Image size and file.")
    backends: list[str] = Field(
        ["moderngl", "warp"],
        min_length=1,
        description="Backend names in order of preference; the first is the default.",
    )
    agreement: Agreement = Field(
        default_factory=Agreement,
        description="Tolerances for `mfpipe compare`, and the check inside a render.",
    )

    @field_validator("frames", mode="before")
    @classmethod
    def _count_or_auto(cls, value: object) -> object:
        if value == "auto" or (isinstance(value, int) and not isinstance(value, bool)):
            return value
        raise PydanticCustomError("frames", "Input should be a frame count or 'auto'")

    @field_validator("frames")
    @classmethod
    def _frames_in_range(cls, value: int | str) -> int | str:
        if isinstance(value, int) and value < 1:
            raise PydanticCustomError(
                "greater_than_equal", "Input should be greater than or equal to {ge}", {"ge": 1}
            )
        if isinstance(value, int) and value > MAX_FRAMES:
            raise PydanticCustomError(
                "less_than_equal",
                "Input should be less than or equal to {le}",
                {"le": MAX_FRAMES},
            )
        return value

    @model_validator(mode="after")
    def _unique(self) -> Pipeline:
        if len(set(self.backends)) != len(self.backends):
            raise ValueError(f"backends are listed twice: {self.backends}")
        kinds = [effect.type for effect in self.effects]
        doubles = sorted({k for k in kinds if kinds.count(k) > 1})
        if doubles:
            raise ValueError(f"each effect may appear once; repeated: {', '.join(doubles)}")
        return self

    @property
    def frame_cap(self) -> int:
        """n to plan for: frames, or convergence.max_frames with frames: auto."""
        return self.convergence.max_frames if self.frames == "auto" else self.frames

    def effect(self, kind: str) -> Effect | None:
        """The enabled effect of this type, or None."""
        return next((e for e in self.effects if e.type == kind and e.enabled), None)
