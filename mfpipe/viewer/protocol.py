"""The messages a page sends, parsed strictly before anything changes.

Each message is a JSON object with a `type`; pydantic checks it against the one model of that
type (no extra keys, no NaN or infinity, numbers within bounds, no deep nesting: its JSON
parser has a recursion limit), so a bad message is one ProtocolError naming the field, and the
view never sees it.
"""

from __future__ import annotations

from typing import Annotated, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from mfpipe_schemas.pipeline import MAX_TARGET

MAX_DRAG = 10_000.0
"""Largest drag (pixels) one orbit or pan message may carry."""

ZOOM_RANGE = (0.05, 20.0)
"""Smallest and largest zoom factor of one message (distance times factor)."""

NAME_CHARS = 64
"""Longest effect, slider or backend name a message may carry."""


class Message(BaseModel):
    """Base of every message: strict types, no extra keys, finite numbers only."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


Name = Annotated[str, Field(min_length=1, max_length=NAME_CHARS)]
Drag = Annotated[float, Field(ge=-MAX_DRAG, le=MAX_DRAG)]


class Ack(Message):
    """The page has shown the last frame it was sent."""

    type: Literal["ack"]


class Rest(Message):
    """The drag or wheel ended: refine at full resolution."""

    type: Literal["rest"]


class Orbit(Message):
    """A drag of (dx, dy) pixels around the target (orbit) or across the view plane (pan)."""

    type: Literal["orbit", "pan"]
    dx: Drag
    dy: Drag
    moving: bool = False
    """More of the same follows (a drag): drawn at reduced resolution until a rest."""


class Zoom(Message):
    """The eye's distance times factor (> 1: out)."""

    type: Literal["zoom"]
    factor: Annotated[float, Field(ge=ZOOM_RANGE[0], le=ZOOM_RANGE[1])]
    moving: bool = False


class Focus(Message):
    """A click at (u, v), fractions of the image's width and height from its top left."""

    type: Literal["focus"]
    u: Annotated[float, Field(ge=0.0, le=1.0)]
    v: Annotated[float, Field(ge=0.0, le=1.0)]


class Effect(Message):
    """An effect toggled (enabled) or one of its sliders moved (name, value)."""

    type: Literal["effect"]
    effect: Name
    enabled: bool | None = None
    name: Name | None = None
    value: float | None = None


class Viewport(Message):
    """The page's image area in CSS pixels: the render size follows it (capped)."""

    type: Literal["viewport"]
    width: Annotated[int, Field(ge=1, le=MAX_TARGET)]
    height: Annotated[int, Field(ge=1, le=MAX_TARGET)]


class Reset(Message):
    """Back to the pipeline file's camera."""

    type: Literal["reset"]


class Save(Message):
    """Send the view as a download: the image in this format and its pipeline YAML."""

    type: Literal["save"]
    format: Literal["png", "exr"] = "png"


class SwitchBackend(Message):
    """Render on another backend (one the page was told can start)."""

    type: Literal["backend"]
    name: Name


MODELS = (Ack, Rest, Orbit, Zoom, Focus, Effect, Viewport, Reset, Save, SwitchBackend)
AnyMessage = Annotated[
    Ack | Rest | Orbit | Zoom | Focus | Effect | Viewport | Reset | Save | SwitchBackend,
    Field(discriminator="type"),
]
_ADAPTER: TypeAdapter[AnyMessage] = TypeAdapter(AnyMessage)

TYPES = tuple(kind for model in MODELS for kind in get_args(model.model_fields["type"].annotation))
"""Every message type, as errors list them."""


class ProtocolError(ValueError):
    """A message that is not one the page may send; the text names what is wrong."""


def parse(text: str) -> AnyMessage:
    """The message in text, or a ProtocolError saying what is wrong with it."""
    try:
        return _ADAPTER.validate_json(text)
    except ValidationError as exc:
        raise ProtocolError(_explain(exc)) from None


def _explain(exc: ValidationError) -> str:
    """A ValidationError in one line per problem, without echoing the input."""
    lines = []
    for error in exc.errors(include_input=False, include_url=False):
        kind, where = error["type"], ".".join(str(part) for part in error["loc"])
        if kind == "union_tag_invalid":
            lines.append(f"unknown message type; the types are: {', '.join(TYPES)}")
        elif kind == "union_tag_not_found":
            lines.append("a message needs a type")
        elif kind in ("dict_type", "model_attributes_type", "model_type"):
            lines.append("a message is a JSON object with a type")
        elif kind == "json_invalid":
            lines.append(f"not a JSON message: {error['msg'].removeprefix('Invalid JSON: ')}")
        else:
            lines.append(f"{where}: {error['msg']}" if where else error["msg"])
    return "; ".join(lines)
