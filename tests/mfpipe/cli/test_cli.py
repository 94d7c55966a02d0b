"""The command line: exit codes, messages without tracebacks, machine-readable plan."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml

from mfpipe.cli import main
from mfpipe_schemas import json_schema_text
from tests.helpers import boxes_pipeline

BOX = {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}


def write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


def test_validate_ok_and_bad(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """validate: 0 for a good file; 1 and one `path: message` line per error for a bad one."""
    good = write(tmp_path / "good.yaml", boxes_pipeline([BOX]))
    bad = write(tmp_path / "bad.yaml", boxes_pipeline([{**BOX, "width": -1}], frames=0))
    assert main(["validate", str(good)]) == 0
    assert main(["validate", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "scene.layers.0.boxes.0.width: Input should be greater than or equal to 0" in err
    assert "frames: Input should be greater than or equal to 1" in err
    assert "Traceback" not in err


def test_schema_prints_the_json_schema(capsys: pytest.CaptureFixture[str]) -> None:
    """schema: the same text as the committed schema file's source."""
    assert main(["schema"]) == 0
    assert capsys.readouterr().out == json_schema_text()


def test_plan_json_lists_passes_and_frames(tmp_path: Path, capsys) -> None:
    """plan --json: passes with their per-frame inputs and n, machine-readable."""
    path = write(tmp_path / "p.yaml", boxes_pipeline([BOX], effects=[{"type": "ssao"}], frames=8))
    assert main(["plan", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 8
    assert [p["name"] for p in summary["passes"]] == ["geometry", "ssao", "shade", "accumulate"]


def test_plan_text_names_each_pass(tmp_path: Path, capsys) -> None:
    """plan: one line per pass, saying when it runs."""
    path = write(tmp_path / "p.yaml", boxes_pipeline([BOX], effects=[{"type": "ssao"}], frames=8))
    assert main(["plan", str(path)]) == 0
    out = capsys.readouterr().out
    assert "geometry    frame 0 only" in out and "ssao        every frame" in out


def noted_pipeline(tmp_path: Path) -> Path:
    """A Voronoi layer from a CSV with one price missing (a data note) and rgba8 over its frame
    limit (a plan note)."""
    (tmp_path / "points.csv").write_text("x,y,price\n0,0,1\n1,0,\n0,1,3\n1,1,4\n")
    layer = {
        "type": "voronoi",
        "points": {"type": "csv", "path": "points.csv", "x": "x", "y": "y"},
        "color": {"field": "price"},
    }
    pipeline = {
        "scene": {"layers": [layer]},
        "effects": [{"type": "antialiasing"}],
        "frames": 64,
        "accumulation": {"format": "rgba8"},
        "output": {"size": [32, 24]},
    }
    return write(tmp_path / "noted.yaml", pipeline)


def test_plan_says_each_data_and_plan_note_once(tmp_path: Path, capsys) -> None:
    """plan: data notes of the sources join the plan's notes, each printed once, nothing else."""
    assert main(["plan", str(noted_pipeline(tmp_path))]) == 0
    out, err = capsys.readouterr()
    notes = [line for line in out.splitlines() if line.startswith("note: ")]
    assert len(notes) == 2, out
    assert "1 of 4 values of 'price' are missing" in notes[0]
    assert "stops resolving" in notes[1]
    assert err == ""


@pytest.mark.gl
def test_render_prints_each_warning_on_one_line(tmp_path: Path, capsys) -> None:
    """render: warnings go to stderr as `mfpipe: data|warning: message`, without Python's file
    name and source line."""
    path = noted_pipeline(tmp_path)
    assert main(["render", str(path), "-q", "-o", str(tmp_path / "out.png")]) == 0
    err = capsys.readouterr().err.splitlines()
    assert any(line.startswith("mfpipe: data: ") and "'price' are missing" in line for line in err)
    assert any(line.startswith("mfpipe: warning: rgba8") for line in err)
    assert not any("Warning:" in line or ".py:" in line for line in err), err


def test_backends_lists_every_backend_with_a_state(capsys: pytest.CaptureFixture[str]) -> None:
    """backends: each registered backend on a line with yes/no and a reason."""
    assert main(["backends"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert {line.split()[0] for line in lines} >= {"moderngl", "warp"}
    assert all(line.split()[1] in ("yes", "no") for line in lines)


def test_unknown_backend_is_reported(capsys: pytest.CaptureFixture[str]) -> None:
    """A backend name nobody registered is listed as unavailable with the registered names."""
    assert main(["backends", "--backends", "vulkan"]) == 0
    assert "not registered" in capsys.readouterr().out


def test_bad_size_argument_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    """--size that is not WxH: argparse usage error (exit 2), no traceback."""
    with pytest.raises(SystemExit) as info:
        main(["plan", "--size", "wide"])
    assert info.value.code == 2
    assert "not WIDTHxHEIGHT" in capsys.readouterr().err


def test_missing_pipeline_file_exits_1(tmp_path: Path, capsys) -> None:
    """A pipeline path that does not exist: exit 1 and a one-line reason."""
    assert main(["plan", str(tmp_path / "nope.yaml")]) == 1
    assert "cannot be read" in capsys.readouterr().err


def test_render_into_missing_folder_fails_before_rendering(tmp_path: Path, capsys) -> None:
    """The output folder is checked first: exit 1, nothing rendered, nothing written."""
    path = write(tmp_path / "p.yaml", boxes_pipeline([BOX]))
    target = tmp_path / "no" / "such" / "dir" / "out.png"
    assert main(["render", str(path), "-o", str(target), "-q"]) == 1
    assert "does not exist" in capsys.readouterr().err
    assert not target.parent.exists()


def test_file_system_errors_are_one_line_not_a_traceback(monkeypatch, capsys) -> None:
    """An OSError from any command (disk full, permissions): exit 1 and one line naming it."""
    import errno
    import os

    import mfpipe_schemas

    def full() -> str:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(mfpipe_schemas, "json_schema_text", full)
    assert main(["schema"]) == 1
    err = capsys.readouterr().err
    assert err == "mfpipe schema: [Errno 28] No space left on device\n"


@pytest.mark.gl
def test_progress_is_printed_as_lines_when_stderr_is_not_a_terminal(tmp_path: Path, capsys) -> None:
    """Without a terminal (CI logs, pipes) render reports progress as plain lines, the first
    one after frame 1, and a summary line; -q silences the progress."""
    path = write(
        tmp_path / "p.yaml", boxes_pipeline([BOX], effects=[{"type": "antialiasing"}], frames=3)
    )
    assert main(["render", str(path), "-o", str(tmp_path / "a.png")]) == 0
    err = capsys.readouterr().err
    assert re.search(r"^\S+ 64x48: frame 1/3 \(\d+\.\d ms per frame, ETA \d+ s\)$", err, re.M), err
    assert "wrote" in err and "3 frames" in err and "\r" not in err
    assert main(["render", str(path), "-o", str(tmp_path / "a.png"), "-q"]) == 0
    assert "frame 1/3" not in capsys.readouterr().err
