"""Legends: the keys scene preparation records, the drawn panel (no overlapping labels, ticks
on the mapping's range), output.legend in the file (the render's pixels kept), the legend in
`mfpipe plan` and in the image metadata; the default palette that grows to 50 distinct colours."""

from __future__ import annotations

import contextlib
import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError
from skimage.color import rgb2lab

import mfpipe
import mfpipe_schemas
from mfpipe import legend, legend_panel, schema_checks
from mfpipe.cli import main
from mfpipe.imageio import read_image
from mfpipe.prepare import prepare_scene
from mfpipe.render_file import legend_path, render_to_file
from mfpipe.sources import DataWarning
from mfpipe.sources.colormaps import CATEGORICAL, default_palette, sample
from mfpipe.sources.keys import CategoricalKey, ContinuousKey, HeightKey, LayerKeys, Swatch
from mfpipe.srgb import srgb_to_linear
from mfpipe_schemas.layers import GeneratedLayer
from mfpipe_schemas.mappings import MISSING_GREY, OTHER_GREY, ColorMapping

COLUMNS, ROWS = 10, 5
"""A grid of 50 points, one category each: Voronoi cells are 10 x 5 squares."""
MIN_DELTA_E = 20.0
"""Bound on the smallest CIE76 distance between two of the default palette's first 50 colours,
and between any of them and the missing and other greys (both are 22.7)."""


def fifty_categories(**output: object) -> mfpipe_schemas.Pipeline:
    """A top-down Voronoi map of 50 square cells, each its own category (and one missing),
    lit flat so each cell's pixels are its albedo; height by a numeric field."""
    x, y = np.meshgrid(np.arange(COLUMNS) * 10.0 + 5.0, np.arange(ROWS) * 10.0 + 5.0)
    labels: list[str | None] = [f"district {k:02d}" for k in range(COLUMNS * ROWS)]
    return mfpipe.load(
        {
            "scene": {
                "layers": [
                    {
                        "type": "voronoi",
                        "points": {
                            "type": "inline",
                            "x": x.ravel().tolist(),
                            "y": y.ravel().tolist(),
                            "fields": {"kind": labels, "size": list(range(1, 51))},
                        },
                        "margin": 0.0,
                        "gap": 1.0,
                        "projection": "none",
                        "height": {"field": "size", "range": [0.0, 0.0001]},
                        "color": {"field": "kind", "colormap": "categorical"},
                    }
                ],
                "ground": None,
                "background": [1.0, 1.0, 1.0],
                "light": {"intensity": 0.0, "ambient": 1.0},
                "camera": {"eye": [50, 25, 200], "target": [50, 25, 0], "up": [0, 1, 0]},
            },
            "output": {"size": [480, 360], **output},
            "frames": 1,
        }
    )


FLAT = "the heights look flat"
"""The data note of fifty_categories' cells, flat on purpose (their heights carry the size)."""


def keys_of(pipeline: mfpipe_schemas.Pipeline, *notes: str) -> tuple:
    """The legend keys scene preparation gives, asserting the data notes it gives (matches)."""
    with contextlib.ExitStack() as expected:
        for note in notes:
            expected.enter_context(pytest.warns(DataWarning, match=note))
        return prepare_scene(pipeline.scene).keys


def lab(srgb: np.ndarray) -> np.ndarray:
    """sRGB colours (K, 3) -> CIELAB (D65), skimage's conversion."""
    return rgb2lab(np.asarray(srgb, np.float64).reshape(-1, 1, 3)).reshape(-1, 3)


# --- palettes -------------------------------------------------------------------------------


def test_nine_categories_or_fewer_keep_tableau_10() -> None:
    """Up to 9 categories the default palette is Tableau 10 without grey (images unchanged)."""
    for count in (1, 3, 9):
        assert np.array_equal(default_palette(count), CATEGORICAL)


def test_fifty_categories_get_fifty_colours_far_apart_in_cielab() -> None:
    """The default palette gives 50 categories 50 colours, Tableau 10's first, each pair at
    least MIN_DELTA_E apart in CIELAB and as far from the missing and other greys."""
    colours = default_palette(50)
    assert colours.shape == (50, 3) and np.array_equal(colours[:9], CATEGORICAL)
    points = lab(colours)
    distances = [np.linalg.norm(a - b) for a, b in itertools.combinations(points, 2)]
    assert min(distances) > MIN_DELTA_E
    greys = lab(np.array([MISSING_GREY, OTHER_GREY]))
    assert np.linalg.norm(points[:, None] - greys[None], axis=2).min() > MIN_DELTA_E


@pytest.mark.slow
def test_fifty_category_map_renders_fifty_distinct_colours_and_lists_fifty_labels(
    backend: str,
) -> None:
    """Each of the 50 cells is drawn in its own colour, the prepared one: the image has 50
    colour clusters of cell pixels; the legend lists the 50 labels."""
    pipeline = fifty_categories()
    with pytest.warns(DataWarning, match=FLAT):
        result = mfpipe.render(pipeline, backend)
    (layer,) = keys_of(pipeline, FLAT)
    expected = srgb_to_linear(np.array([s.srgb for s in layer.color.swatches]))
    pixels = result.image[..., :3].reshape(-1, 3)
    nearest = np.linalg.norm(pixels[:, None] - expected[None], axis=2)
    matched = nearest.min(axis=1) < 1e-3
    found = np.bincount(nearest.argmin(axis=1)[matched], minlength=50)
    assert (found >= 5).all(), found  # every category covers pixels of its cell
    assert len({s.label for s in layer.color.swatches}) == 50
    assert layer.color.other is None
    assert json.loads(result.metadata()["legend"]) == legend.describe([layer])
    fig = legend_panel.figure(keys_of(pipeline, FLAT), "right", (480, 360))
    texts = {t.get_text() for t in fig.texts}
    assert {f"district {k:02d} (1)" for k in range(50)} <= texts


@pytest.mark.parametrize(("where", "size"), [("right", (640, 360)), ("bottom", (640, 360))])
def test_fifty_labels_do_not_overlap_and_fit_the_panel(where: str, size: tuple) -> None:
    """Laid out in several columns, no two texts of the panel overlap, and all lie inside."""
    fig = legend_panel.figure(keys_of(fifty_categories(), FLAT), where, size)
    renderer = fig.canvas.get_renderer()
    boxes = [t.get_window_extent(renderer) for t in fig.texts]
    assert len(boxes) > 50
    for a, b in itertools.combinations(boxes, 2):
        assert not a.overlaps(b), (a, b)
    width, height = fig.canvas.get_width_height()
    assert all(b.x0 >= 0 and b.y0 >= 0 and b.x1 <= width and b.y1 <= height for b in boxes)
    assert (height if where == "right" else width) == (size[1] if where == "right" else size[0])
    keys = keys_of(fifty_categories(), FLAT)
    first, again = (legend_panel.panel(keys, where, size) for _ in range(2))
    assert np.array_equal(first, again)  # the same legend, the same pixels


def test_other_and_missing_are_their_own_entries() -> None:
    """A palette shorter than the categories: the rest is one 'other' entry (how many
    categories and objects), values without a category one 'missing' entry, in other greys."""
    from mfpipe.sources.keys import recorded
    from mfpipe.sources.mapping import colors
    from mfpipe.sources.tabular import Table

    labels = [f"c{k:02d}" for k in range(12)] + ["c00", None, None]
    spec = ColorMapping(field="kind", colormap="categorical", palette="tab10")
    missing = pytest.warns(DataWarning, match="2 of 15 values of 'kind' are missing")
    other = pytest.warns(DataWarning, match="'kind' has 12 categories, the palette colours 10")
    with missing, other, recorded() as keys:
        colors(spec, Table("test", {"kind": labels}, len(labels)))
    (key,) = keys
    assert len(key.swatches) == 10 and key.swatches[0].label == "c00"
    assert key.swatches[0].count == 2
    assert (key.other.label, key.other.count, key.other.srgb) == ("other (2 categories)", 2,
                                                                  OTHER_GREY)  # fmt: skip
    assert (key.missing.label, key.missing.count, key.missing.srgb) == ("missing", 2, MISSING_GREY)


# --- continuous keys and height scales ------------------------------------------------------


@pytest.mark.parametrize("scale", ["linear", "sqrt", "log"])
@pytest.mark.parametrize("reverse", [False, True])
def test_colour_bar_ticks_lie_on_the_range_and_colours_are_the_mappings(
    scale: str, reverse: bool
) -> None:
    """The bar spans the key's range on its scale; its ticks (at least two) lie inside it; its
    end colours are the colormap's ends the way the mapping paints them (reversed or not)."""
    key = ContinuousKey("price", "cividis", scale, reverse, (3.0, 4500.0), None)
    fig = legend_panel.figure([_layer(key)], "right", (300, 200))
    (axes,) = fig.axes
    assert axes.get_xscale() == {"linear": "linear", "sqrt": "function", "log": "log"}[scale]
    assert np.allclose(axes.get_xlim(), (3.0, 4500.0))
    ticks = axes.get_xticks()
    assert len(ticks) >= 2 and (ticks >= 3.0 - 1e-9).all() and (ticks <= 4500.0 + 1e-9).all()
    edges, colours = legend_panel.bar_colours(key)
    assert np.isclose(edges[0], 3.0) and np.isclose(edges[-1], 4500.0)
    low, high = sample("cividis", np.array([0.0, 1.0]))
    assert np.allclose(colours[0], high if reverse else low, atol=0.01)
    assert np.allclose(colours[-1], low if reverse else high, atol=0.01)


def test_height_scale_gives_domain_ends_at_range_ends() -> None:
    """The height bars stand at the domain's ends at the range's heights (log scale between)."""
    steps = legend_panel.height_steps(HeightKey("size", "log", (10.0, 10000.0), (2.0, 20.0), 0))
    assert steps[0] == (10.0, 2.0) and steps[-1] == (10000.0, 20.0)
    assert np.allclose([v for v, _ in steps], [10.0, 100.0, 1000.0, 10000.0])
    assert np.allclose([h for _, h in steps], [2.0, 8.0, 14.0, 20.0])


def _layer(key: ContinuousKey) -> object:
    """A layer's keys with only a colour key."""
    return LayerKeys(0, "voronoi", key, None)


def test_prepared_keys_hold_the_domains_the_mapping_used() -> None:
    """The voronoi example's keys: the price range and living space domain of its data."""
    example = mfpipe.load(Path(__file__).parents[2] / "examples" / "voronoi.yaml")
    (layer,) = keys_of(example, "8 of 400 values of 'price' are missing")
    assert layer.color.range == (124000.0, 1045000.0) and layer.color.missing.count == 8
    assert layer.height.domain == (28.0, 182.0) and layer.height.range == (20.0, 260.0)


# --- colormap names -------------------------------------------------------------------------


def test_any_matplotlib_colormap_name_and_a_one_line_error_for_others() -> None:
    """colormap takes matplotlib's names (cividis, YlOrRd_r); a typo names close ones (the check
    mfpipe's validation context brings)."""
    context = schema_checks.context()

    def mapping(colormap: str) -> ColorMapping:
        return ColorMapping.model_validate({"field": "v", "colormap": colormap}, context=context)

    assert mapping("YlOrRd_r").colormap == "YlOrRd_r"
    assert GeneratedLayer.model_validate({"colormap": "cividis"}, context=context)
    with pytest.raises(ValidationError) as caught:
        mapping("viridys")
    (error,) = caught.value.errors()
    assert error["loc"][0] == "colormap" and "\n" not in error["msg"]
    assert "no colormap 'viridys': did you mean viridis" in error["msg"]
    with pytest.raises(ValidationError, match="no colormap 'nope'"):
        GeneratedLayer.model_validate({"colormap": "nope"}, context=context)


# --- output.legend, metadata and plan -------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".png", ".tif", ".exr"])
def test_legend_right_keeps_the_render_and_the_legend_reads_back(
    tmp_path: Path, backend: str, suffix: str
) -> None:
    """output.legend: right widens the file by the panel; the rendered part is bit-identical
    to legend: none, the panel is the drawn one (linear in EXR); metadata holds the legend."""
    plain, wide = tmp_path / f"none{suffix}", tmp_path / f"right{suffix}"
    with pytest.warns(DataWarning, match=FLAT):
        assert render_to_file(fifty_categories(), plain, backend).complete
        pipeline = fifty_categories(legend="right")
        assert render_to_file(pipeline, wide, backend).complete
    image, meta = read_image(plain)
    composed, composed_meta = read_image(wide)
    height, width = image.shape[:2]
    assert composed.shape[0] == height and composed.shape[1] > width
    assert np.array_equal(composed[:, :width], image)
    drawn = legend_panel.panel(keys_of(pipeline, FLAT), "right", (width, height))
    stored = composed[:, width:, :3]
    expected = srgb_to_linear(drawn) if suffix == ".exr" else drawn
    assert np.allclose(stored, expected, atol=1e-5 if suffix == ".exr" else 0.5 / 255)
    described = legend.describe(keys_of(pipeline, FLAT))
    assert json.loads(meta["legend"]) == json.loads(composed_meta["legend"]) == described


@pytest.mark.warp
def test_legend_bottom_and_file(tmp_path: Path) -> None:
    """bottom adds rows under the image; file leaves the image as it is and writes
    NAME.legend.png with the panel."""
    bottom, side = tmp_path / "bottom.png", tmp_path / "side.png"
    with pytest.warns(DataWarning, match=FLAT):
        render_to_file(fifty_categories(legend="bottom"), bottom, "warp")
        render_to_file(fifty_categories(legend="file"), side, "warp")
    image = read_image(side)[0]
    assert image.shape[:2] == (360, 480)
    under = read_image(bottom)[0]
    assert under.shape[1] == 480 and under.shape[0] > 360
    assert np.array_equal(under[:360], image)
    drawn, meta = read_image(legend_path(side))
    assert drawn.shape[0] == 360 and json.loads(meta["legend"])[0]["color"]["kind"] == "categorical"


def test_plan_lists_the_legend(capsys: pytest.CaptureFixture) -> None:
    """`mfpipe plan` prints the legend section: fields, categories with hex colours, heights;
    --json has it under "legend"."""
    example = str(Path(__file__).parents[2] / "examples" / "montreal.yaml")
    assert main(["plan", example]) == 0
    text = capsys.readouterr().out
    assert main(["plan", example, "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert "legend:\n  layer 0 (extrude) colour: 'winner', categorical, 3 colours" in text
    assert "#4e79a7      29  Coderre" in text
    assert "height: 'total', linear, 0 .. 11,050 -> 0 .. 6,000 world units" in text
    assert summary["legend"][0]["color"]["categories"][0] == {
        "label": "Coderre",
        "color": "#4e79a7",
        "count": 29,
    }


def test_a_scene_without_mappings_says_so() -> None:
    """No layer maps a field: the panel and the plan say so, the metadata is an empty list."""
    box = {"x": 0, "y": 0, "width": 1, "depth": 1, "height": 1}
    keys = keys_of(mfpipe.load({"scene": {"layers": [{"type": "boxes", "boxes": [box]}]}}))
    assert keys == ()
    texts = [t.get_text() for t in legend_panel.figure(keys, "right", (64, 48)).texts]
    assert texts == ["no layer maps a field to colour or height"]
    assert legend.lines(keys) == ["legend: no layer maps a field"]
    assert legend.metadata(keys) == "[]"


def test_a_generated_city_keys_its_colours_by_height() -> None:
    """A generated layer colours by building height: its key is that colormap over
    height_range (world units)."""
    layer = {"type": "generated", "count": 20, "height_range": [3, 30], "colormap": "cividis"}
    (keys,) = keys_of(mfpipe.load({"scene": {"layers": [layer]}}))
    assert keys.color == ContinuousKey("height", "cividis", "linear", False, (3.0, 30.0), None)
    assert keys.height is None


def test_labels_are_drawn_as_one_line_of_plain_text() -> None:
    """A label with a line break, dollar signs or 40 characters stays one plain line (no
    mathtext), cut with an ellipsis."""
    swatches = (Swatch("two\nlines", (1, 0, 0), 1), Swatch("$x$", (0, 1, 0), 2),
                Swatch("a" * 40, (0, 0, 1), 3))  # fmt: skip
    key = LayerKeys(0, "extrude", CategoricalKey("kind", swatches, None, None), None)
    fig = legend_panel.figure([key], "right", (200, 100))
    texts = [t.get_text() for t in fig.texts]
    assert texts == ["kind", "two lines (1)", "$x$ (2)", "a" * 27 + "… (3)"]
    assert not any(t.get_parse_math() for t in fig.texts)
