"""The benchmark pipelines: the paper's scenes x effect stacks x resolutions."""

from __future__ import annotations

from benchmarks.conftest import SCENES

EFFECTS = {
    "antialiasing": {"type": "antialiasing"},
    "depth_of_field": {"type": "depth_of_field", "coc": 0.01},
    "ssao": {"type": "ssao", "radius": 6, "samples_per_frame": 4},
    "soft_shadows": {"type": "soft_shadows", "map_size": 1024, "bias": 0.15},
}
"""Per-IF settings as cheap as the paper's (Fig. 2: "a simplified shadow pass and 4 SSAO samples
per IF are sufficient"): the accumulation supplies the quality."""

STACKS = {
    "none": (),
    **{name: (name,) for name in EFFECTS},
    "paper": ("antialiasing", "depth_of_field", "ssao"),
    "all": tuple(EFFECTS),
}
"""The effects of each stack of conftest.EFFECT_STACKS; "paper" is the paper's benchmark stack
(AA, DoF and SSAO, no soft shadows)."""


def pipeline(scene: str, effects: str, size: str, frames: int) -> dict:
    """The pipeline of one benchmark case."""
    width, height = (int(v) for v in size.split("x"))
    return {
        "scene": {"layers": [{"type": "generated", "count": SCENES[scene], "seed": 1}]},
        "effects": [EFFECTS[name] for name in STACKS[effects]],
        "frames": frames,
        "output": {"size": [width, height]},
    }
