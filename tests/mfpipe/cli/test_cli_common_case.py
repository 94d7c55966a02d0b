"""`mfpipe render` without YAML: camera and effect flags, one output rule (beside the input,
-o FILE or -o DIR/), lossy formats, a note when a file is replaced, unknown names refused with
a "did you mean" (exit 2)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest

from mfpipe.cli import main
from mfpipe.cli.main import build_parser
from mfpipe.cli.scene_flags import apply
from mfpipe.default import default_pipeline
from mfpipe.imageio import read_image
from mfpipe.parse import validate
from mfpipe.plan import make_plan
from mfpipe.prepare import prepare_scene
from tests.mfpipe.cli.test_cli_usage import usage_error

FAST = ["--size", "32x18", "--frames", "1", "-q"]
"""A render of the city as small and short as it gets."""


def flags(*argv: str) -> argparse.Namespace:
    """The parsed arguments of `mfpipe render ARGV`."""
    return build_parser().parse_args(["render", *argv])


def test_camera_flags_place_the_eye() -> None:
    """--azimuth/--elevation/--distance/--fov: the eye stands where they say around the target."""
    args = flags("--azimuth", "30", "--elevation", "40", "--distance", "250", "--fov", "25")
    pipeline = apply(default_pipeline(), args)
    assert pipeline.scene.camera.fov == 25.0
    camera = make_plan(pipeline, prepare_scene(pipeline.scene)).camera
    x, y, z = camera.eye - camera.target
    assert math.degrees(math.atan2(y, x)) == pytest.approx(30.0)
    assert math.degrees(math.atan2(z, math.hypot(x, y))) == pytest.approx(40.0)
    assert math.hypot(x, y, z) == pytest.approx(250.0)


def test_placing_flags_free_a_given_eye() -> None:
    """A pipeline with a fixed eye: --azimuth makes the eye auto (placed by the flags)."""
    data = default_pipeline().model_dump()
    data["scene"]["camera"]["eye"] = [0.0, -300.0, 200.0]
    moved = apply(validate(data), flags("--azimuth", "10"))
    assert moved.scene.camera.eye == "auto" and moved.scene.camera.azimuth == 10.0
    assert apply(validate(data), flags("--fov", "20")).scene.camera.eye == (0.0, -300.0, 200.0)


def test_effects_flag_sets_the_stack() -> None:
    """--effects: the listed effects in that order, the pipeline's own settings kept (the city's
    SSAO entry), defaults for the others; none: no effects."""
    city = default_pipeline()
    chosen = apply(city, flags("--effects", "ssao,aa"))
    assert [e.type for e in chosen.effects] == ["ssao", "antialiasing"]
    assert chosen.effects[0] == city.effect("ssao")
    assert apply(city, flags("--effects", "none")).effects == []
    assert [e.type for e in apply(city, flags("--effects", "shadows,dof")).effects] == [
        "soft_shadows",
        "depth_of_field",
    ]


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--effects", "aa,sao"], "argument --effects: unknown effect 'sao'; did you mean ssao"),
        (["--effects", "antialising"], "did you mean antialiasing?"),
        (["--effects", ","], "names no effect"),
        (["--backend", "modrngl"], "no registered backend in 'modrngl'; did you mean moderngl?"),
        (["--backend", "vulkan"], "no registered backend in 'vulkan'; registered: moderngl"),
        (["--elevation", "95"], "argument --elevation: elevation 95 is not between 0 and 90"),
        (["--distance", "-1"], "argument --distance: distance -1 is not over 0"),
        (["--fov", "nan"], "argument --fov: fov nan is not between 0 and 180"),
    ],
)
def test_unknown_names_and_bad_values_exit_2(
    capsys: pytest.CaptureFixture[str], argv: list[str], named: str
) -> None:
    """One error line after the usage, exit 2, as for every other bad flag value."""
    assert named in usage_error(capsys, "render", *argv)


@pytest.mark.gl
def test_the_issue_s_command_writes_a_jpeg(
    tmp_path: Path, monkeypatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mfpipe render --azimuth 30 --elevation 40 --effects aa,ssao -o city.jpg`, as written."""
    monkeypatch.chdir(tmp_path)
    argv = ["render", "--azimuth", "30", "--elevation", "40", "--effects", "aa,ssao"]
    assert main([*argv, "-o", "city.jpg"]) == 0
    image, meta = read_image(tmp_path / "city.jpg")
    assert image.shape == (540, 960, 3) and meta["frames"] == "64"
    assert "wrote city.jpg: 64 frames" in capsys.readouterr().err


@pytest.mark.gl
def test_output_folder_gets_the_pipeline_s_file_name(
    tmp_path: Path, monkeypatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """`mfpipe render -o outdir/` makes outdir and writes outdir/render.png; -o of a folder or
    of a name without extension does the same."""
    monkeypatch.chdir(tmp_path)
    assert main(["render", "-o", "outdir/"]) == 0
    assert read_image(tmp_path / "outdir" / "render.png")[0].shape == (540, 960, 4)
    (tmp_path / "there").mkdir()
    for given in ("there", "new"):
        assert main(["render", "-o", given, *FAST]) == 0
        assert (tmp_path / given / "render.png").is_file()
    assert not (tmp_path / "render.png").exists()


@pytest.mark.gl
def test_replacing_a_file_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A second render to the same file replaces it with a note (not silently)."""
    out = tmp_path / "city.png"
    assert main(["render", "-o", str(out), *FAST]) == 0
    assert "replaced" not in capsys.readouterr().err
    assert main(["render", "-o", str(out), *FAST]) == 0
    assert f"note: replaced the existing {out}" in capsys.readouterr().err


@pytest.mark.gl
@pytest.mark.parametrize("suffix", [".jpg", ".jpeg", ".webp"])
def test_lossy_formats_are_written_close_to_the_png(tmp_path: Path, suffix: str) -> None:
    """.jpg/.jpeg/.webp: 8-bit sRGB RGB, within a few levels of the PNG of the same render
    (measured at 160x90: mean 0.016 for JPEG, 0.014 for WebP)."""
    small = ["--size", "160x90", "--frames", "1", "-q"]
    assert main(["render", "-o", str(tmp_path / "a.png"), *small]) == 0
    assert main(["render", "-o", str(tmp_path / f"a{suffix}"), *small]) == 0
    png, _ = read_image(tmp_path / "a.png")
    lossy, _ = read_image(tmp_path / f"a{suffix}")
    assert lossy.shape == (90, 160, 3)
    assert float(np.abs(lossy - png[..., :3]).mean()) < 0.025


@pytest.mark.gl
def test_a_mesh_writes_beside_itself(
    tmp_path: Path, monkeypatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The one output rule: a mesh file writes NAME.png beside the mesh, as a pipeline file
    writes beside the pipeline (before, meshes wrote into the current folder)."""
    import trimesh

    (tmp_path / "meshes").mkdir()
    trimesh.creation.box().export(tmp_path / "meshes" / "cube.obj")
    (tmp_path / "cwd").mkdir()
    monkeypatch.chdir(tmp_path / "cwd")
    assert main(["render", str(tmp_path / "meshes" / "cube.obj"), *FAST]) == 0
    assert (tmp_path / "meshes" / "cube.png").is_file()
    assert list((tmp_path / "cwd").iterdir()) == []


def test_render_help_says_what_pipeline_may_be_and_where_the_image_goes(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """--help: PIPELINE's kinds, the output rule and three examples."""
    with pytest.raises(SystemExit):
        main(["render", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for words in (
        "a pipeline (.yaml, .yml or .json), a mesh file",
        "or nothing: the built-in city",
        "Where the image goes: beside the input.",
        "-o DIR/",
        "An existing file is replaced, with a note.",
        "mfpipe render --azimuth 30 --elevation 40 --effects aa,ssao -o city.jpg",
        "mfpipe render examples/voronoi.yaml -o outdir/",
    ):
        assert words in text, words
