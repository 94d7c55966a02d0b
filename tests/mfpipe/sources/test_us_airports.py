"""The us_airports example, a 56-category map of real data: every state drawn in its own colour
and listed in the legend; auto fits the map to the boundary and the points inside it, so
territories across an ocean (Guam, Palau) neither drag the projection to the world's nor move
its centre."""

from __future__ import annotations

import contextlib
import csv
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import shapely

import mfpipe
import mfpipe_schemas
from mfpipe import legend_panel
from mfpipe.sources import DataWarning
from mfpipe.sources.projection import scene_crs
from mfpipe.sources.voronoi import read_scatter
from mfpipe.srgb import srgb_to_linear
from tests.mfpipe.test_legend import keys_of

EXAMPLE = Path(__file__).parents[3] / "examples" / "us_airports.yaml"
AIRPORTS = EXAMPLE.parent / "data" / "airports.csv"
NO_CELL = {"PR", "VI", "GU", "CQ", "AS"}
"""The states of the table whose airports all lie outside Natural Earth's USA: Puerto Rico, the
Virgin Islands, Guam, the Northern Mariana Islands and American Samoa."""


def flat(pipeline: mfpipe_schemas.Pipeline) -> dict:
    """The example lit flat without ground or effects, so each cell's pixels are its albedo."""
    data = pipeline.model_dump()
    data["scene"]["ground"] = None
    data["scene"]["light"] = {"intensity": 0.0, "ambient": 1.0}
    data["effects"] = []
    data["frames"] = 1
    data["output"]["legend"] = "none"
    return data


def states() -> dict[str, int]:
    """Airports per state of the committed table (NA: none)."""
    with AIRPORTS.open(newline="", encoding="utf-8") as handle:
        rows = [r["state"] for r in csv.DictReader(handle) if r["state"] != "NA"]
    return {s: rows.count(s) for s in set(rows)}


@contextlib.contextmanager
def data_notes() -> Iterator[None]:
    """The two data notes the example's airports give each time its layer is built."""
    outside = pytest.warns(DataWarning, match="77 of 3376 points have no cell")
    with outside, pytest.warns(DataWarning, match="12 of 3376 values of 'state' are missing"):
        yield


@pytest.mark.slow
def test_us_map_draws_at_least_fifty_distinct_category_colours(backend: str) -> None:
    """At 960x540 each of the 51 states with cells (50 and DC) covers pixels in its own colour,
    the legend's: 51 distinct category colours; only the states without a cell have none."""
    pipeline = mfpipe.load(EXAMPLE)
    with data_notes():
        result = mfpipe.render(flat(pipeline), backend)
    with data_notes():
        (layer,) = keys_of(pipeline)
    assert len(layer.color.swatches) == 56 and layer.color.other is None
    expected = srgb_to_linear(np.array([s.srgb for s in layer.color.swatches]))
    pixels = result.image[..., :3].reshape(-1, 3)
    pixels = pixels[(pixels < 0.999).any(axis=1)]  # not the white background
    nearest = np.linalg.norm(pixels[:, None] - expected[None], axis=2)
    matched = nearest.min(axis=1) < 1e-3
    found = np.bincount(nearest.argmin(axis=1)[matched], minlength=len(expected))
    missing = {s.label for s, n in zip(layer.color.swatches, found, strict=True) if n == 0}
    assert missing == NO_CELL and (found > 0).sum() == 51 >= 50


def test_us_legend_lists_every_state_of_the_data_with_its_count() -> None:
    """The swatches are the table's 56 states (DC and the territories included), each label
    drawn in the panel with its airport count, and the 12 without a state as missing."""
    with data_notes():
        (layer,) = keys_of(mfpipe.load(EXAMPLE))
    counts = states()
    assert {s.label: s.count for s in layer.color.swatches} == counts
    assert layer.color.missing is not None and layer.color.missing.count == 12
    texts = {t.get_text() for t in legend_panel.figure([layer], "right", (640, 360)).texts}
    assert {f"{label} ({count})" for label, count in counts.items()} <= texts
    assert "missing (12)" in texts


def lonlat_layer(tmp_path: Path, points: list[tuple[float, float]]) -> object:
    """A voronoi layer of lon/lat points clipped to a 2° square around 100° W, 40° N."""
    (tmp_path / "p.csv").write_text(
        "lon,lat\n" + "".join(f"{x},{y}\n" for x, y in points), encoding="utf-8"
    )
    square = shapely.to_geojson(shapely.box(-101.0, 39.0, -99.0, 41.0))
    (tmp_path / "b.geojson").write_text(
        f'{{"type":"Feature","properties":{{}},"geometry":{square}}}', encoding="utf-8"
    )
    spec = {
        "scene": {
            "layers": [
                {
                    "type": "voronoi",
                    "points": {
                        "type": "csv",
                        "path": str(tmp_path / "p.csv"),
                        "x": "lon",
                        "y": "lat",
                    },
                    "boundary": {"path": str(tmp_path / "b.geojson")},
                }
            ]
        }
    }
    return mfpipe.load(spec).scene.layers[0]


@pytest.mark.parametrize("far", [(144.8, 13.5), (-66.0, 18.4)])  # Guam, Puerto Rico
def test_auto_projection_ignores_points_outside_the_boundary(
    tmp_path: Path, far: tuple[float, float]
) -> None:
    """A far point outside the boundary gives the same auto projection as none: Lambert
    azimuthal equal-area centred on the square (not Equal Earth, not pulled towards it)."""
    inside = [(-100.5, 39.5), (-99.5, 40.5), (-100.2, 40.6)]
    alone = scene_crs([read_scatter(lonlat_layer(tmp_path, inside)).request])
    with_far = scene_crs([read_scatter(lonlat_layer(tmp_path, [*inside, far])).request])
    assert with_far.coordinate_operation.method_name == "Lambert Azimuthal Equal Area"
    assert with_far.equals(alone)
