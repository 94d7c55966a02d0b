"""Regenerating the image hashes says which cases moved: the lines the commit must explain."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.backends import test_image_hashes as hashes


def test_moved_cases_names_each_moved_new_and_gone_case_per_device() -> None:
    """A changed hash is 'moved', a case only after is 'new', only before is 'gone'; equal
    hashes and devices not regenerated say nothing."""
    old = {
        "warp on cpu": {"stack:none": "a", "stack:ssao": "b", "mesh:flat": "c"},
        "moderngl on llvmpipe": {"stack:none": "a"},
        "warp on cuda": {"stack:none": "z"},
    }
    new = {
        "warp on cpu": {"stack:none": "a", "stack:ssao": "B", "mesh:smooth": "d"},
        "moderngl on llvmpipe": {"stack:none": "a"},
        "warp on cuda": {"stack:none": "z"},
    }
    assert hashes.moved_cases(old, new) == [
        "warp on cpu: mesh:flat gone",
        "warp on cpu: mesh:smooth new",
        "warp on cpu: stack:ssao moved",
    ]
    assert hashes.moved_cases(new, new) == []


def test_regenerating_prints_the_moved_cases(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """regenerate() rewrites the file and prints the cases whose hashes changed (a fake backend
    whose one case's hash moved, so no image is rendered)."""
    path = tmp_path / "hashes.json"
    path.write_text(json.dumps({"fake on cpu": {"stack:none": "old", "stack:all": "same"}}))

    class State:
        name, available = "fake", True

    monkeypatch.setattr(hashes, "HASHES", path)
    monkeypatch.setattr(hashes, "CASES", ["stack:none", "stack:all"])
    monkeypatch.setattr(hashes.plugins, "status", lambda *names: [State()])
    monkeypatch.setattr(hashes, "device_key", lambda backend: f"{backend} on cpu")
    monkeypatch.setattr(
        hashes, "image_hash", lambda case, b: "same" if case == "stack:all" else "x"
    )
    hashes.regenerate()
    assert "fake on cpu: stack:none moved" in capsys.readouterr().err
    assert json.loads(path.read_text()) == {"fake on cpu": {"stack:none": "x", "stack:all": "same"}}
