"""Legends as data: what a scene's colours and heights mean, as JSON and as text.

The keys come from scene preparation (mfpipe.sources.keys), so a legend lists exactly the
categories, colours and domains the render used: `mfpipe plan` prints lines(), image files
carry metadata() under the key `legend`, and mfpipe.legend_panel draws them.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

from mfpipe.sources.keys import CategoricalKey, ContinuousKey, HeightKey, LayerKeys, Swatch


def _hex(srgb: Sequence[float]) -> str:
    """An sRGB colour in [0, 1] as '#rrggbb'."""
    return "#" + "".join(f"{round(min(max(c, 0.0), 1.0) * 255):02x}" for c in srgb)


def _number(value: float) -> str:
    """A data value for a label: integers with thousands separators, others to 3 figures."""
    if value == int(value) and abs(value) < 1e7:
        return f"{int(value):,}"
    return f"{value:.3g}"


def _swatch(swatch: Swatch | None) -> dict | None:
    """A swatch as JSON: label, hex colour, object count."""
    if swatch is None:
        return None
    return {"label": swatch.label, "color": _hex(swatch.srgb), "count": swatch.count}


def _colour(key: CategoricalKey | ContinuousKey) -> dict:
    """A colour key as JSON."""
    if isinstance(key, CategoricalKey):
        return {
            "field": key.field,
            "kind": "categorical",
            "categories": [_swatch(s) for s in key.swatches],
            "other": _swatch(key.other),
            "missing": _swatch(key.missing),
        }
    return {
        "field": key.field,
        "kind": "continuous",
        "colormap": key.colormap,
        "scale": key.scale,
        "reverse": key.reverse,
        "range": list(key.range) if key.range else None,
        "missing": _swatch(key.missing),
    }


def _height(key: HeightKey) -> dict:
    """A height key as JSON."""
    return {
        "field": key.field,
        "scale": key.scale,
        "domain": list(key.domain) if key.domain else None,
        "range": list(key.range),
        "missing": key.missing,
    }


def describe(keys: Sequence[LayerKeys]) -> list[dict]:
    """The legend as JSON-ready data: per layer, its colour and height keys."""
    return [
        {
            "layer": k.layer,
            "type": k.type,
            "color": _colour(k.color) if k.color else None,
            "height": _height(k.height) if k.height else None,
        }
        for k in keys
    ]


def metadata(keys: Sequence[LayerKeys]) -> str:
    """The legend as ASCII JSON without whitespace, for an image file's `legend` metadata key.

    Spaces (only inside labels, the separators being compact) are written as the escape
    \\u0020, so the value survives the `key=value key=value` ImageDescription that TIFF files
    carry the metadata in (mfpipe.imageio.read_image)."""
    return json.dumps(describe(keys), separators=(",", ":")).replace(" ", "\\u0020")


def _entry_line(entry: dict) -> str:
    """One swatch of the plan's legend section: hex colour, count, label."""
    return f"      {entry['color']}  {entry['count']:>6}  {entry['label']}"


def lines(keys: Sequence[LayerKeys]) -> list[str]:
    """The legend section of `mfpipe plan`: per layer field, kind, colours (hex) and ranges."""
    out = ["legend:" if keys else "legend: no layer maps a field"]
    for layer in describe(keys):
        where = f"  layer {layer['layer']} ({layer['type']})"
        colour, height = layer["color"], layer["height"]
        if colour and colour["kind"] == "categorical":
            count = len(colour["categories"])
            out.append(f"{where} colour: {colour['field']!r}, categorical, {count} colours")
            extra = [colour["other"], colour["missing"]]
            out += [_entry_line(e) for e in colour["categories"] + extra if e]
        elif colour:
            span = " .. ".join(map(_number, colour["range"])) if colour["range"] else "no values"
            reverse = ", reversed" if colour["reverse"] else ""
            out.append(
                f"{where} colour: {colour['field']!r}, {colour['colormap']} "
                f"({colour['scale']}{reverse}), {span}"
            )
            out += [_entry_line(colour["missing"])] if colour["missing"] else []
        if height:
            domain = " .. ".join(map(_number, height["domain"])) if height["domain"] else "none"
            heights = " .. ".join(map(_number, height["range"]))
            missing = f", {height['missing']} at the lowest (no value)" if height["missing"] else ""
            out.append(
                f"{where} height: {height['field']!r}, {height['scale']}, {domain} -> "
                f"{heights} world units{missing}"
            )
    return out
