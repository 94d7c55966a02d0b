"""The study's options: sweeps and modes by name, and a scheduler address that is no scheduler
(mfpipe.cluster checks it: tests/mfpipe/test_cluster.py) refused in one line."""

from __future__ import annotations

import pytest

from mfpipe.accuracy import SWEEPS, StudyError, study_modes, study_sweeps
from tests.helpers import banner_server


def test_sweeps_and_modes_are_named_or_all() -> None:
    assert study_sweeps(None) == SWEEPS and study_sweeps("format, kernel") == ("format", "kernel")
    assert study_modes("own") == ("own",)
    with pytest.raises(StudyError, match=r"unknown sweep\(s\) \['colour'\]; known: kernel, form"):
        study_sweeps("kernel,colour")
    with pytest.raises(StudyError, match=r"unknown mode\(s\) \['later'\]; known: own, prefix"):
        study_modes("later")


def test_the_command_line_says_it_in_one_line_and_exits_2(capsys) -> None:
    from mfpipe.cli import main

    address, done = banner_server(b"HTTP/1.1 400 Bad Request\r\n\r\n" * 8)
    try:
        code = main(["accuracy", "--scheduler", address, "-q"])
    finally:
        done.set()
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert err.startswith(f"mfpipe accuracy: scheduler {address}: no Dask scheduler")
    assert main(["accuracy", "--sweeps", "kernel,nope", "-q"]) == 2
    assert "unknown sweep(s) ['nope']" in capsys.readouterr().err
    assert main(["accuracy", "--scheduler", "local:0", "-q"]) == 2
    assert "mfpipe accuracy: scheduler 'local:0': '0' is no worker count" in capsys.readouterr().err
