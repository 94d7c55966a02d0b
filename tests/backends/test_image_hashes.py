"""Refactors keep images byte-identical: every example, the default pipeline and every effect
stack renders to the committed hashes on each backend (tests/backends/image_hashes.json).

A change that is meant to move pixels records new hashes, and its commit says why:
`python -m tests.backends.test_image_hashes` (from the repository's root) rewrites the file for the
backends and devices of this machine, and prints each case that moved (moved_cases).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest

import mfpipe
import mfpipe_schemas
from mfpipe import plugins
from mfpipe.default import mesh_pipeline

ROOT = Path(__file__).parents[2]
HASHES = Path(__file__).with_name("image_hashes.json")
SIZE, FRAMES = (64, 36), 4
DEFAULT_EFFECTS = [e.model_dump() for e in mfpipe.load(ROOT / "mfpipe" / "default.yaml").effects]
STACKS = {
    "none": [],
    **{e["type"]: [e] for e in DEFAULT_EFFECTS},
    "all": DEFAULT_EFFECTS,
    "all_rgba8_stochastic": DEFAULT_EFFECTS,
    "fog": [{"type": "fog"}],
    "all_fog": [*DEFAULT_EFFECTS, {"type": "fog"}],
}
"""The default city with no effect, each of its effects alone, all of them, and fog (not in the
default pipeline) alone and with all of them."""
CASES = (
    [f"example:{p.stem}" for p in sorted((ROOT / "examples").glob("*.yaml"))]
    + [f"stack:{name}" for name in STACKS]
    + [f"mesh:{shading}" for shading in ("smooth", "flat")]
)
"""... and a torus mesh file (`mfpipe render torus.ply`) smooth- and flat-shaded."""


@functools.cache
def torus_file() -> Path:
    """A 32 x 16 torus written as PLY once per process (trimesh's torus is deterministic)."""
    import trimesh

    path = Path(tempfile.mkdtemp(prefix="mfpipe-hashes-")) / "torus.ply"
    trimesh.creation.torus(1.0, 0.4, major_sections=32, minor_sections=16).export(path)
    return path


def pipeline_of(case: str) -> mfpipe_schemas.Pipeline | dict:
    """The pipeline a case renders: an example file (the software map of examples/data, not of
    the whole checkout), or the default city with a stack."""
    kind, name = case.split(":")
    if kind == "mesh":
        data = mesh_pipeline(torus_file()).model_dump()
        data["scene"]["layers"][0]["shading"] = name
        return data
    if kind == "example" and name == "software_map":  # it maps the tree, which every commit moves
        data = mfpipe.load(ROOT / "examples" / f"{name}.yaml").model_dump()
        data["scene"]["layers"][0]["source"]["path"] = str(ROOT / "examples" / "data")
        return data
    if kind == "example":
        return mfpipe.load(ROOT / "examples" / f"{name}.yaml")
    data = mfpipe.load(ROOT / "mfpipe" / "default.yaml").model_dump()
    data["effects"] = STACKS[name]
    if name == "all_rgba8_stochastic":
        data["accumulation"] = {"format": "rgba8", "rounding": "stochastic"}
    return data


def image_hash(case: str, backend: str) -> str:
    """sha256 of the float32 multi-frame of a case on a backend."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # data notes of the examples
        result = mfpipe.render(pipeline_of(case), backend, frames=FRAMES, size=SIZE)
    return hashlib.sha256(np.ascontiguousarray(result.image).tobytes()).hexdigest()


def device_key(backend: str) -> str:
    """The backend and the kind of device it runs on ('moderngl on llvmpipe', 'warp on cpu'):
    hashes hold for one rasterizer; a new version of it that moves a bit fails the test."""
    (state,) = plugins.status([backend])
    return f"{backend} on {state.runs_on.split(' (')[0]}"


@pytest.mark.parametrize("case", CASES)
def test_image_is_byte_identical_to_the_recorded_one(case: str, backend: str) -> None:
    """The multi-frame's bytes equal the hash recorded for this backend and device."""
    recorded = json.loads(HASHES.read_text())
    key = device_key(backend)
    if key not in recorded:
        message = f"no hashes recorded for {key}: run python -m tests.backends.test_image_hashes"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    assert image_hash(case, backend) == recorded[key][case]


def moved_cases(old: dict[str, dict[str, str]], new: dict[str, dict[str, str]]) -> list[str]:
    """One line per case whose hash a regeneration changed, added or dropped, per device key:
    what the commit that records new hashes must explain."""
    lines = []
    for key in sorted(new):
        before, after = old.get(key, {}), new[key]
        for case in sorted(set(before) | set(after)):
            if case not in before:
                lines.append(f"{key}: {case} new")
            elif case not in after:
                lines.append(f"{key}: {case} gone")
            elif before[case] != after[case]:
                lines.append(f"{key}: {case} moved")
    return lines


def regenerate() -> None:
    """Rewrite the hash file for this machine's available backends, printing what moved."""
    old = json.loads(HASHES.read_text()) if HASHES.exists() else {}
    table = {key: dict(cases) for key, cases in old.items()}
    for state in plugins.status():
        if state.available:
            key = device_key(state.name)
            table[key] = {case: image_hash(case, state.name) for case in CASES}
            print(f"{key}: {len(CASES)} hashes", file=sys.stderr)
    HASHES.write_text(json.dumps(table, indent=2, sort_keys=True) + "\n")
    lines = moved_cases(old, table)
    print("\n".join(lines) if lines else "no case moved", file=sys.stderr)


if __name__ == "__main__":
    regenerate()
