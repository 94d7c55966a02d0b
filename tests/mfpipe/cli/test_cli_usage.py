"""Command-line mistakes get the usual answer: one line naming the flag, the subcommand's usage,
exit 2; a closed pipe is a quiet exit; --version and `python -m mfpipe` work."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import mfpipe
from mfpipe.cli import main
from mfpipe.imageio import read_image
from tests.helpers import boxes_pipeline

BOX = {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}


def usage_error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """The error line of a command that argparse refuses (exit 2), checked to be one line
    after the subcommand's own usage."""
    with pytest.raises(SystemExit) as info:
        main(list(argv))
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith(f"usage: mfpipe {argv[0]} "), err
    (line,) = [line for line in err.splitlines() if "error:" in line]
    assert "Traceback" not in err
    return line


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["render", "--size", "-5x10"], "argument --size: '-5x10': each side must be 1 to 32768"),
        (["render", "--size", "100000x100000"], "argument --size: '100000x100000'"),
        (["render", "--size", "12x"], "argument --size: '12x' is not WIDTHxHEIGHT"),
        (["render", "--frames", "0"], "argument --frames: 0 is not in 1..1048576"),
        (["render", "--frames", "-3"], "argument --frames: -3 is not in 1..1048576"),
        (["plan", "--frames", "2000000"], "argument --frames: 2000000 is not in 1..1048576"),
        (["compare", "--frames", "x"], "argument --frames: 'x' is not an integer"),
        (["accuracy", "--reference-frames", "0"], "argument --reference-frames: 0 is not in"),
        (["render", "--backend", ","], "argument --backend: ',' names no backend"),
    ],
)
def test_bad_flag_values_name_the_flag(capsys, argv: list[str], named: str) -> None:
    """Each bad value is refused by its flag with the subcommand's usage (before, --frames 0
    printed the top-level usage, -5x10 said "expected one argument", 100000x100000 said
    "overrides: output.size.0")."""
    assert named in usage_error(capsys, *argv)


def test_compare_needs_two_backends(capsys) -> None:
    """compare with one backend: one line naming --backends and an example, exit 2 (it was a
    ValueError traceback)."""
    assert main(["compare", "--backends", "moderngl"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert "--backends names only 'moderngl'" in line and "--backends moderngl,warp" in line


def test_backend_flag_takes_a_preference_list(tmp_path: Path, backend: str, capsys) -> None:
    """--backend a,b is a preference order, as the pipeline's backends list is: an unknown
    first name falls back to the next, with a note saying why."""
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(boxes_pipeline([BOX], output={"size": [16, 12]})))
    out = tmp_path / "out.png"
    argv = ["render", str(path), "-o", str(out), "-q", "--backend", f"nosuch,{backend}"]
    assert main(argv) == 0
    assert read_image(out)[1]["backend"] == backend
    assert "nosuch (not registered" in capsys.readouterr().err


def test_version_flag_and_module_entry_point() -> None:
    """`mfpipe --version` and `python -m mfpipe --version` print the installed version."""
    assert mfpipe.__version__ and mfpipe.__version__ != "0+unknown"
    done = subprocess.run(
        [sys.executable, "-m", "mfpipe", "--version"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"mfpipe {mfpipe.__version__}"


def test_closed_pipe_is_a_quiet_exit() -> None:
    """`mfpipe plan | head -1`: the reader closes the pipe before mfpipe writes; mfpipe exits
    with 128 + SIGPIPE and prints nothing (it printed "[Errno 32] Broken pipe")."""
    with subprocess.Popen(
        [sys.executable, "-m", "mfpipe", "plan"], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    ) as child:  # leaving closes its stderr too
        assert child.stdout is not None and child.stderr is not None
        child.stdout.close()  # before the child has imported anything, let alone written
        err = child.stderr.read().decode()
        assert child.wait(timeout=120) == 141
    assert err == ""
