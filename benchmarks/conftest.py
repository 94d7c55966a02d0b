"""Benchmark options: which backends, scenes, effect stacks and resolutions to run.

Defaults run the full matrix of the paper's scenarios; narrow it for a quick look, e.g.
``pytest benchmarks/ --scenes small --sizes 1280x720 --effects none,all``.
"""

from __future__ import annotations

import pytest

SCENES = {"small": 96, "medium": 6693, "large": 22840}
EFFECT_STACKS = (
    "none",
    "antialiasing",
    "depth_of_field",
    "ssao",
    "soft_shadows",
    "paper",
    "all",
)
"""Effect stacks: none, each effect alone, the paper's benchmark stack (AA + DoF + SSAO, its
1 695 ms per MF(32) on a GT 650M) and all four (see scenarios.STACKS)."""
SIZES = ("1280x720", "1920x1080")


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("mfpipe")
    group.addoption("--backends", default="moderngl,warp", help="comma-separated backends")
    group.addoption("--scenes", default=",".join(SCENES), help="small,medium,large")
    group.addoption("--effects", default=",".join(EFFECT_STACKS), help="effect stacks")
    group.addoption("--sizes", default=",".join(SIZES), help="resolutions WxH")


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    options = metafunc.config.option
    for name, values in (
        ("backend", options.backends),
        ("scene", options.scenes),
        ("effects", options.effects),
        ("size", options.sizes),
    ):
        if name in metafunc.fixturenames:
            metafunc.parametrize(name, [v for v in values.split(",") if v])
