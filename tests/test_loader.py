"""Loading pipeline files: YAML and JSON, safe parsing, errors with line and column."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from mfpipe import PipelineError, load

GOOD_YAML = """\
scene:
  layers:
    - type: boxes
      boxes:
        - {x: 0, y: 0, width: 1, depth: 1, height: 2}
effects:
  - type: antialiasing
frames: 8
"""


def test_yaml_and_json_load_to_the_same_pipeline(tmp_path: Path) -> None:
    """The two file formats are interchangeable."""
    import yaml

    (tmp_path / "p.yaml").write_text(GOOD_YAML)
    (tmp_path / "p.json").write_text(json.dumps(yaml.safe_load(GOOD_YAML)))
    assert load(tmp_path / "p.yaml") == load(tmp_path / "p.json")


def test_yaml_errors_carry_line_and_column(tmp_path: Path) -> None:
    """A bad value in a YAML file is reported with the line and column where it stands."""
    (tmp_path / "p.yaml").write_text(GOOD_YAML.replace("frames: 8", "frames: -3"))
    with pytest.raises(PipelineError) as info:
        load(tmp_path / "p.yaml")
    assert info.value.issues == [
        "frames: Input should be greater than or equal to 1 (line 8, column 9)"
    ]


def test_unknown_key_is_reported_at_its_place(tmp_path: Path) -> None:
    """extra="forbid": a misspelt key is an error, not silently ignored."""
    (tmp_path / "p.yaml").write_text(GOOD_YAML.replace("height: 2", "heigth: 2"))
    with pytest.raises(PipelineError) as info:
        load(tmp_path / "p.yaml")
    text = "\n".join(info.value.issues)
    assert "scene.layers.0.boxes.0.heigth: Extra inputs are not permitted" in text
    assert "scene.layers.0.boxes.0.height: Field required" in text


def test_yaml_object_construction_is_refused(tmp_path: Path) -> None:
    """YAML is parsed safely: python tags are a parse error, never executed."""
    (tmp_path / "p.yaml").write_text("scene: !!python/object/apply:os.system ['echo hi']\n")
    with pytest.raises(PipelineError) as info:
        load(tmp_path / "p.yaml")
    assert "not valid YAML" in info.value.issues[0]


@pytest.mark.parametrize("text", ["", "[1, 2]", "just text", "{"])
def test_non_mapping_documents_are_clear_errors(tmp_path: Path, text: str) -> None:
    """Empty files, lists, scalars and broken syntax give one clear message."""
    (tmp_path / "p.yaml").write_text(text)
    with pytest.raises(PipelineError) as info:
        load(tmp_path / "p.yaml")
    assert info.value.issues and info.value.issues[0].startswith("(")


def test_unreadable_file_is_a_pipeline_error(tmp_path: Path) -> None:
    """A missing pipeline file is a PipelineError, not an OSError traceback."""
    with pytest.raises(PipelineError, match="cannot be read"):
        load(tmp_path / "missing.yaml")
