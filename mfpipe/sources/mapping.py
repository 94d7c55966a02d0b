"""Data fields -> heights and linear colours through the height and colour mapping models.

Missing cells, and values a scale cannot take (<= 0 for log, < 0 for sqrt), are never dropped:
heights put them at the range's low end, colours paint them missing_color, and a data note
counts them.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from mfpipe.schemas.layers import ColorMapping, ColorSpec, HeightMapping, HeightSpec
from mfpipe.sources.colormaps import CATEGORICAL, palette, sample
from mfpipe.sources.notes import note
from mfpipe.sources.tabular import Table
from mfpipe.srgb import srgb_to_linear


def _transform(values: np.ndarray, scale: str) -> np.ndarray:
    """Values on the scale (NaN where the scale is undefined or the value missing)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        if scale == "log":
            return np.where(values > 0.0, np.log10(np.where(values > 0.0, values, 1.0)), np.nan)
        if scale == "sqrt":
            return np.where(values >= 0.0, np.sqrt(np.abs(values)), np.nan)
    return values


def normalised(
    table: Table, field: str, scale: str, domain: tuple[float, float] | None, what: str
) -> np.ndarray:
    """Field values mapped to [0, 1] over the domain (clamped); NaN where missing, noted.

    The domain defaults to the field's min..max; where it is a single value, t = 1.
    """
    values = table.numbers(field)
    scaled = _transform(values, scale)
    missing = np.isnan(values)
    unscalable = np.isnan(scaled) & ~missing
    if missing.any():
        note(
            f"{table.source}: {int(missing.sum())} of {len(values)} values of {field!r} are "
            f"missing; {what}"
        )
    if unscalable.any():
        note(
            f"{table.source}: {int(unscalable.sum())} values of {field!r} are outside the "
            f"{scale} scale's domain; {what}"
        )
    if domain is not None:
        low, high = _transform(np.asarray(domain, np.float64), scale)
    elif np.isnan(scaled).all():
        return scaled
    else:
        low, high = np.nanmin(scaled), np.nanmax(scaled)
    if high == low:
        return np.where(np.isnan(scaled), np.nan, 1.0)
    return np.clip((scaled - low) / (high - low), 0.0, 1.0)


def heights(spec: HeightSpec, table: Table) -> np.ndarray:
    """(N,) heights in world units: a constant, or the mapped field."""
    if not isinstance(spec, HeightMapping):
        return np.full(table.rows, float(spec))
    low, high = spec.range
    t = normalised(table, spec.field, spec.scale, spec.domain, "they stand at the lowest height")
    return np.where(np.isnan(t), low, low + np.nan_to_num(t) * (high - low))


def _palette(spec: ColorMapping, ranked: list[str]) -> dict[str, np.ndarray]:
    """Category -> sRGB colour, for the categories the palette has a colour for."""
    if isinstance(spec.palette, dict):
        return {label: np.asarray(spec.palette[label]) for label in ranked if label in spec.palette}
    table = CATEGORICAL if spec.palette is None else palette(spec.palette, len(ranked))
    table = table[::-1] if spec.reverse else table
    return dict(zip(ranked, table, strict=False))


def _categories(table: Table, spec: ColorMapping) -> np.ndarray:
    """(N, 3) sRGB: one palette colour per category (most frequent first), other_color for
    the categories it has none for, NaN where the value is missing."""
    labels = table.texts(spec.field)
    counts = Counter(label for label in labels if label is not None)
    ranked = sorted(counts, key=lambda label: (-counts[label], label))
    colours = _palette(spec, ranked)
    other = np.asarray(spec.other_color, np.float64)
    missing = np.full(3, np.nan)
    srgb = np.array([missing if label is None else colours.get(label, other) for label in labels])
    if None in labels:
        note(
            f"{table.source}: {labels.count(None)} of {len(labels)} values of "
            f"{spec.field!r} are missing; they are drawn in the missing colour"
        )
    if len(colours) < len(ranked):
        note(
            f"{table.source}: {spec.field!r} has {len(ranked)} categories, the palette colours "
            f"{len(colours)}; the other {len(ranked) - len(colours)} take the other colour"
        )
    return srgb.reshape(len(labels), 3)


def colors(spec: ColorSpec, table: Table) -> np.ndarray:
    """(N, 3) linear RGB: a constant, or the mapped field (missing_color where missing)."""
    if not isinstance(spec, ColorMapping):
        return np.tile(srgb_to_linear(spec), (table.rows, 1))
    if spec.colormap == "categorical":
        srgb = _categories(table, spec)
    else:
        what = "they are drawn in the missing colour"
        t = normalised(table, spec.field, spec.scale, spec.range, what)
        t = 1.0 - t if spec.reverse else t
        srgb = np.where(np.isnan(t)[:, None], np.nan, sample(spec.colormap, np.nan_to_num(t)))
    srgb = np.where(np.isnan(srgb), np.asarray(spec.missing_color), srgb)
    return srgb_to_linear(srgb)
