"""Legend keys: what a layer's colour and height mappings mean, recorded where they are computed.

The mapping code (mfpipe.sources.mapping) knows the ranked categories, the palette's colours and
the data domains; it records them here as it maps, so a legend never recomputes them. Imports
nothing of mfpipe, so the scene contract can name these types.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass


@dataclass(frozen=True)
class Swatch:
    """One colour of a legend and what it stands for."""

    label: str
    srgb: tuple[float, float, float]
    count: int
    """How many objects (cells, prisms, leaves) have this colour."""


@dataclass(frozen=True)
class CategoricalKey:
    """A categorical colour mapping: a swatch per coloured category, most frequent first."""

    field: str
    swatches: tuple[Swatch, ...]
    other: Swatch | None
    """The categories the palette has no colour for (label: how many), or None if none."""
    missing: Swatch | None
    """The objects without a value, or None if none."""


@dataclass(frozen=True)
class ContinuousKey:
    """A continuous colour mapping: data values over range run along the colormap."""

    field: str
    colormap: str
    scale: str
    reverse: bool
    range: tuple[float, float] | None
    """Data values at the colormap's low and high ends; None when no value is mappable."""
    missing: Swatch | None


@dataclass(frozen=True)
class HeightKey:
    """A height mapping: data values over domain stand at heights over range (world units)."""

    field: str
    scale: str
    domain: tuple[float, float] | None
    """Data values at range's low and high ends; None when no value is mappable."""
    range: tuple[float, float]
    missing: int
    """How many objects stand at range[0] for want of a mappable value."""


ColourKey = CategoricalKey | ContinuousKey
"""What a colour mapping records."""


@dataclass(frozen=True)
class LayerKeys:
    """The keys of one scene layer (index in scene.layers); None where it maps no field."""

    layer: int
    type: str
    color: ColourKey | None
    height: HeightKey | None


_RECORDED: ContextVar[list[ColourKey | HeightKey] | None] = ContextVar("keys", default=None)
"""The keys of the innermost recorded() block, if any."""


def record(key: ColourKey | HeightKey) -> None:
    """Hand a mapping's key to the enclosing recorded() block (outside one, drop it)."""
    keys = _RECORDED.get()
    if keys is not None:
        keys.append(key)


@contextmanager
def recorded() -> Iterator[list[ColourKey | HeightKey]]:
    """Collect the keys that record() gets inside the block."""
    keys: list[ColourKey | HeightKey] = []
    token = _RECORDED.set(keys)
    try:
        yield keys
    finally:
        _RECORDED.reset(token)


def layer_keys(layer: int, kind: str, keys: list[ColourKey | HeightKey]) -> LayerKeys | None:
    """The keys recorded while building one layer, or None if it mapped no field."""
    color = next((k for k in keys if not isinstance(k, HeightKey)), None)
    height = next((k for k in keys if isinstance(k, HeightKey)), None)
    if color is None and height is None:
        return None
    return LayerKeys(layer, kind, color, height)
