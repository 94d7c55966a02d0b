"""Accuracy: errors fall with frames, AA meets its supersampled reference, numbers are real."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from mfpipe import load, metrics, references
from mfpipe.accuracy import accuracy, stacks, write_report
from tests.helpers import boxes_pipeline

BOXES = [
    {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 2, "color": "#d95f02"},
    {"x": 1.5, "y": 0.2, "width": 1, "depth": 1.5, "height": 1, "color": "#1b9e77"},
]
EFFECTS = [
    {"type": "antialiasing"},
    {"type": "depth_of_field", "coc": 0.03},
    {"type": "ssao", "radius": 0.6, "intensity": 1.5},
    {"type": "soft_shadows", "map_size": 512},
]


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch) -> None:
    """References go to a fresh folder per test, so a test never reads another's cache."""
    monkeypatch.setenv("MFPIPE_CACHE", str(tmp_path / "cache"))


def pipeline(effects: list[dict], **top: object):
    scene = {"light": {"angular_radius": 6}}
    return load(boxes_pipeline(BOXES, effects=effects, scene=scene, **top))


@pytest.mark.parametrize("effect", EFFECTS, ids=[e["type"] for e in EFFECTS])
def test_error_decreases_with_frames(backend: str, effect: dict) -> None:
    """RMSE vs the converged reference at 1, 4, 16, 64 frames falls overall (64 < 1/2 of 1)
    and never rises by more than 25 % between checkpoints (a noisy step is allowed)."""
    report = accuracy(
        pipeline([effect]), [backend], frames=(1, 4, 16, 64), sweeps=(), reference_frames=256
    )
    errors = [r.rmse for r in report.rows if r.reference == "converged"]
    assert len(errors) == 4
    assert errors[-1] < 0.5 * errors[0], errors
    assert all(b < 1.25 * a for a, b in itertools.pairwise(errors)), errors


def test_aa_converges_to_the_supersampled_reference(backend: str) -> None:
    """64 shuffled-Poisson frames reach >= 38 dB PSNR against the 8x8 box-filtered frame
    (measured about 43-49 dB); a single frame is far off (< 32 dB): aliased edges."""
    p = pipeline([EFFECTS[0]])
    ref = references.supersampled(p, backend)
    report = accuracy(p, [backend], frames=(1, 64), sweeps=(), reference_frames=64)
    psnr = {r.frames: r.psnr for r in report.rows if r.reference == "supersampled"}
    assert psnr[64] >= 38.0 and psnr[1] < 32.0, psnr
    assert ref.shape == (48, 64, 4)


def test_thin_lens_reference_matches_the_vertex_offset_dof(backend: str) -> None:
    """Two code paths to one thin lens: the camera moved on the lens (CPU matrices) and the
    view-space vertex offset agree once both have converged (>= 35 dB)."""
    p = pipeline([EFFECTS[1]])
    lens = references.thin_lens(p, backend, samples=256)
    offset = references.converged(p, backend, frames=256)
    assert metrics.psnr(lens, offset) >= 35.0


def test_numbers_come_from_real_renders(backend: str) -> None:
    """Changing the scene changes the report: nothing in it is canned."""
    a = accuracy(pipeline([EFFECTS[2]]), [backend], frames=(1, 4), sweeps=(), reference_frames=16)
    data = boxes_pipeline(BOXES[:1], effects=[EFFECTS[2]], scene={"light": {"angular_radius": 6}})
    b = accuracy(load(data), [backend], frames=(1, 4), sweeps=(), reference_frames=16)
    assert [r.rmse for r in a.rows] != [r.rmse for r in b.rows]
    assert all(r.seconds > 0 for r in a.rows)


def test_report_files_and_target_crossings(backend: str, tmp_path) -> None:
    """The report writes CSV, JSON and one plot per sweep; targets are first crossings."""
    report = accuracy(
        pipeline([EFFECTS[0]]),
        [backend],
        frames=(1, 4, 16),
        sweeps=("format",),
        reference_frames=32,
    )
    files = {p.name for p in write_report(report, tmp_path)}
    assert {"rows.csv", "report.json"} <= files
    assert any(name.endswith("-antialiasing-format-converged.png") for name in files)
    for reached in report.reached():
        rows = [
            r
            for r in report.rows
            if (r.option, r.reference) == (reached["option"], reached["reference"])
        ]
        hits = [r.frames for r in rows if r.psnr >= report.target_psnr]
        assert reached["frames"] == (hits[0] if hits else None)


def test_stacks_are_each_effect_alone_and_all() -> None:
    """The study's stacks: one per enabled effect, plus all of them together."""
    names = list(stacks(pipeline(EFFECTS)))
    assert names == ["antialiasing", "depth_of_field", "ssao", "soft_shadows", "all"]


def test_lens_view_keeps_the_focal_plane_fixed() -> None:
    """A point at view depth f projects to the same place from every lens position."""
    view = np.eye(4)
    point = np.array([0.3, -0.2, -5.0, 1.0])
    for lens in ([0.1, 0.0], [0.0, -0.2], [0.05, 0.05]):
        moved = references.lens_view(view, np.array(lens), 5.0) @ point
        np.testing.assert_allclose(moved[:2] / -moved[2], point[:2] / -point[2], atol=1e-12)
        assert not np.allclose(
            (references.lens_view(view, np.array(lens), 5.0) @ [0.3, -0.2, -9.0, 1.0])[:2],
            [0.3, -0.2],
        )
