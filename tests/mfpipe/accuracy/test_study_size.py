"""A study at a reduced size scales the passes sized with the image (variants.at_size)."""

from __future__ import annotations

import math

from mfpipe import effects
from mfpipe.accuracy import DEFAULT, at_size, stacks
from mfpipe.accuracy.table import scaled_lines
from mfpipe.accuracy.variants import EFFECT_SWEEPS, options, with_setting
from mfpipe.default import default_pipeline
from mfpipe.viewer.renderers import previewed
from mfpipe_schemas.effects import MIN_MAP_SIZE


def _map(data: dict) -> int:
    return next(e["map_size"] for e in data["effects"] if e["type"] == "soft_shadows")


def test_the_study_keeps_the_shadow_maps_texels_per_pixel() -> None:
    written = default_pipeline()
    assert tuple(written.output.size) == (960, 540) and _map(written.model_dump()) == 2048
    small = at_size(written, DEFAULT.size)
    assert tuple(small.output.size) == DEFAULT.size
    share = math.sqrt(DEFAULT.size[0] * DEFAULT.size[1] / (960 * 540))
    assert _map(small.model_dump()) == math.ceil(2048 * share) == 274
    assert at_size(written, (960, 540)) is written and at_size(written, None) is written
    wide = at_size(written, (1920, 540))  # another shape: the share of the pixels' count
    assert _map(wide.model_dump()) == math.ceil(2048 * math.sqrt(2))


def test_shadow_map_options_are_shares_of_the_map_as_written() -> None:
    sweep = EFFECT_SWEEPS["shadow_map"]
    full = stacks(default_pipeline())["soft_shadows"]
    assert options(full, sweep) == (512, 1024, 2048, 4096)
    assert options(full, sweep, costlier=False) == (512, 1024, 2048)
    small = stacks(at_size(default_pipeline(), DEFAULT.size))["soft_shadows"]
    assert options(small, sweep) == (69, 137, 274, 548)
    assert _map(with_setting(small, "shadow_map", "137")) == 137
    tiny = stacks(at_size(default_pipeline(), (8, 8)))["soft_shadows"]
    assert _map(tiny) == 23 and options(tiny, sweep) == (MIN_MAP_SIZE, 23, 46)


def test_scaling_stops_at_the_schemas_least_map_and_the_viewer_uses_it() -> None:
    data = default_pipeline().model_dump()
    tiny = effects.image_scaled(data, 0.001)
    assert _map(tiny) == MIN_MAP_SIZE
    assert _map(data) == 2048, "the data given is not changed"
    preview = previewed(data)
    assert _map(preview) == 1024 and preview["output"]["size"] == [480, 270]


def test_the_report_says_what_was_scaled() -> None:
    meta = {"as_written_size": [960, 540], "scaled": {"soft_shadows.map_size": [2048, 274]}}
    (line,) = scaled_lines(meta)
    assert "960x540" in line and "soft_shadows.map_size 2048 -> 274" in line
    assert scaled_lines({"scaled": {}}) == []
