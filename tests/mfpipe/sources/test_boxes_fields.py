"""Boxes layers map fields: box fields (records or columns) and a joined table's colour and lift
the boxes, legend keys list them, and bad fields or joins are one-line errors at their field."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pandas
import pytest
import yaml

import mfpipe
from mfpipe import SceneError, legend
from mfpipe.cli import main
from mfpipe.errors import PipelineError
from mfpipe.loader import validate
from mfpipe.scale import HEIGHT_SHARE
from mfpipe.sources import DataWarning, Triangles, build_layer
from mfpipe.sources.colormaps import default_palette, sample
from mfpipe.srgb import srgb_to_linear
from mfpipe_schemas import BoxesLayer
from tests.helpers import boxes_pipeline

COLOURS = {"shop": "#d95f02", "home": "#1b9e77", "park": "#7570b3"}
KINDS = ["home", "shop", "home", "park"]
"""Four boxes in a row: home twice (the most frequent category), shop and park once."""
VALUES = [10.0, 40.0, None, 25.0]


def records(**extra: object) -> list[dict]:
    """The four boxes as records with fields id, kind and v (box 3 has no v)."""
    return [
        {"x": 2.0 * i, "y": 0, "width": 1, "depth": 1, "height": 1,
         "fields": {"id": f"b{i}", "kind": kind} | ({} if v is None else {"v": v})} | extra
        for i, (kind, v) in enumerate(zip(KINDS, VALUES, strict=True))
    ]  # fmt: skip


def columns(**fields: list) -> dict:
    """The four boxes as columns with the given fields."""
    return {"x": [0.0, 2.0, 4.0, 6.0], "y": [0.0] * 4, "width": [1.0] * 4, "depth": [1.0] * 4,
            "height": [1.0] * 4, "fields": fields}  # fmt: skip


def layer(spec: dict, base: Path | None = None) -> BoxesLayer:
    """A validated boxes layer (paths relative to base)."""
    return BoxesLayer.model_validate({"type": "boxes"} | spec, context={"base_dir": base})


def noted(spec: dict, base: Path | None = None) -> tuple[Triangles, str]:
    """The layer built, and the data notes it gave, one per line."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        tri = build_layer(layer(spec, base))
    return tri, "\n".join(str(w.message) for w in caught if w.category is DataWarning)


def box_colours(tri: Triangles) -> np.ndarray:
    """(B, 3) linear colour of each box (its first face's; all its faces share it)."""
    return tri.colors.reshape(-1, 12, 3)[:, 0]


def box_heights(tri: Triangles) -> np.ndarray:
    """(B,) height of each box (boxes of positive height keep all 12 faces)."""
    return tri.positions.reshape(-1, 12, 3, 3)[..., 2].max(axis=(1, 2))


CATEGORICAL = {"field": "kind", "colormap": "categorical"}


def test_a_categorical_field_colours_each_box_by_its_category_most_frequent_first() -> None:
    """home (twice) takes the palette's first colour, park and shop (once each, by name) the
    next; the legend key lists the three categories with their counts."""
    tri, notes = noted({"boxes": records(), "color": CATEGORICAL})
    first, second, third = srgb_to_linear(default_palette(3)[:3])
    np.testing.assert_array_equal(box_colours(tri), [first, third, first, second])
    (keys,) = tri.keys
    assert [(s.label, s.count) for s in keys.color.swatches] == [
        ("home", 2), ("park", 1), ("shop", 1),
    ]  # fmt: skip
    assert keys.type == "boxes" and keys.height is None and notes == ""


def test_a_numeric_field_colours_through_the_colormap_and_paints_missing_grey() -> None:
    """v from 10 to 40 runs viridis end to end; box 3 (no v) is missing_color, noted."""
    spec = {"boxes": columns(v=VALUES), "color": {"field": "v", "missing_color": "#000000"}}
    tri, notes = noted(spec)
    expected = srgb_to_linear(sample("viridis", np.array([0.0, 1.0, 0.0, 0.5])))
    expected[2] = 0.0
    np.testing.assert_allclose(box_colours(tri), expected, atol=1e-12)
    assert tri.keys[0].color.range == (10.0, 40.0) and tri.keys[0].color.missing.count == 1
    assert "1 of 4 values of 'v' are missing" in notes


def test_a_height_mapping_overrides_the_boxes_heights() -> None:
    """range [2, 8] over v 10..40: heights 2, 8, 2 (missing: the lowest), 5; the key says so."""
    tri, _ = noted({"boxes": records(), "height": {"field": "v", "range": [2, 8]}})
    np.testing.assert_allclose(box_heights(tri), [2.0, 8.0, 2.0, 5.0])
    assert tri.keys[0].height.domain == (10.0, 40.0) and tri.keys[0].height.missing == 1


def test_an_auto_height_range_is_a_share_of_the_boxes_footprint() -> None:
    """auto: the highest box is HEIGHT_SHARE of the footprint's diagonal (7 x 1 world units)."""
    tri, _ = noted({"boxes": columns(v=[1, 2, 3, 4]), "height": {"field": "v"}})
    top = tri.positions[..., 2].max()  # the lowest box (v = 1) is flat: its sides are dropped
    assert top == pytest.approx(HEIGHT_SHARE * np.hypot(7.0, 1.0))


def test_constant_layer_height_and_colour_replace_every_boxs_own() -> None:
    """height: 3 and color: a constant stand for every box, with no legend key."""
    tri, _ = noted({"boxes": records(color="#ff0000"), "height": 3, "color": "#0000ff"})
    np.testing.assert_allclose(box_heights(tri), 3.0)
    np.testing.assert_array_equal(box_colours(tri), np.tile([0.0, 0.0, 1.0], (4, 1)))
    assert tri.keys == ()


@pytest.mark.parametrize("suffix", ["csv", "parquet"])
def test_a_join_from_csv_or_parquet_colours_like_inline_fields(tmp_path: Path, suffix: str) -> None:
    """kind and v joined on id from a table give the colours and heights of the same fields
    inline; the box without a row (b3) and the row without a box (b9) are noted."""
    frame = pandas.DataFrame({"id": ["b0", "b1", "b2", "b9"], "kind": [*KINDS[:3], "lake"],
                              "v": [10.0, 40.0, 25.0, 1.0]})  # fmt: skip
    if suffix == "csv":
        frame.to_csv(tmp_path / "t.csv", index=False)
    else:
        frame.to_parquet(tmp_path / "t.parquet")
    mapped = {"color": CATEGORICAL, "height": {"field": "v", "range": [1, 4]}}
    join = {"path": f"t.{suffix}", "column": "id"}
    joined, notes = noted({"boxes": columns(id=["b0", "b1", "b2", "b3"]), "join": join} | mapped,
                          tmp_path)  # fmt: skip
    inline, _ = noted({"boxes": columns(kind=[*KINDS[:3], None], v=[10, 40, 25, None])} | mapped)
    np.testing.assert_array_equal(box_colours(joined), box_colours(inline))
    np.testing.assert_array_equal(box_heights(joined), box_heights(inline))
    assert "1 of 4 boxes have no row in" in notes and "(id 'b3')" in notes
    assert "1 rows match no box of boxes (id 'b9')" in notes


def test_a_key_twice_in_the_join_table_is_an_error_naming_it(tmp_path: Path) -> None:
    """Two rows of key b1: a SceneError at join.column naming the key and both rows."""
    (tmp_path / "t.csv").write_text("id,kind\nb0,a\nb1,b\nb1,c\n")
    spec = {"boxes": records(), "join": {"path": "t.csv", "column": "id"}, "color": CATEGORICAL}
    with pytest.raises(SceneError, match="key 'b1' of column 'id' appears twice") as info:
        build_layer(layer(spec, tmp_path))
    assert info.value.field == ("join", "column")


def test_the_legend_and_plan_list_the_boxes_categories(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """mfpipe.legend.describe and `mfpipe plan` list the boxes layer's three categories."""
    pipeline = boxes_pipeline(records())
    pipeline["scene"]["layers"][0]["color"] = CATEGORICAL
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(pipeline))
    (described,) = legend.describe(build_layer(mfpipe.load(path).scene.layers[0]).keys)
    assert described["type"] == "boxes"
    assert [c["label"] for c in described["color"]["categories"]] == ["home", "park", "shop"]
    assert main(["plan", str(path)]) == 0
    out = capsys.readouterr().out
    assert "layer 0 (boxes) colour: 'kind', categorical, 3 colours" in out
    for count, label in [(2, "home"), (1, "park"), (1, "shop")]:
        assert re.search(rf"#[0-9a-f]{{6}} +{count}  {label}\n", out), out


# --- errors ------------------------------------------------------------------------------------


def one_line_error(spec: dict, base: Path | None = None) -> tuple[str, tuple | None]:
    """The one line a bad boxes layer gives (a pipeline error: its line after the heading), and
    the layer field a SceneError is about."""
    with pytest.raises((PipelineError, SceneError)) as info:
        pipeline = boxes_pipeline([])
        pipeline["scene"]["layers"][0] = {"type": "boxes"} | spec
        build_layer(validate(pipeline, base_dir=base).scene.layers[0])
    lines = str(info.value).strip().splitlines()
    assert len(lines) == (2 if isinstance(info.value, PipelineError) else 1), lines
    return lines[-1].strip(), getattr(info.value, "field", None)


def test_mapping_a_field_the_boxes_lack_names_the_field_and_the_ones_there_are() -> None:
    """color.field kinds (a typo): 'no field', the fields listed, at color.field."""
    line, field = one_line_error({"boxes": records(), "color": {"field": "kinds"}})
    assert line == "boxes: no field 'kinds'; the fields are: id, kind, v"
    assert field == ("color", "field")
    _, field = one_line_error({"boxes": columns(), "height": {"field": "v"}})
    assert field == ("height", "field")


def test_a_field_column_of_the_wrong_length_is_named() -> None:
    """fields.v with three values for four boxes: one line naming fields.v and its length."""
    line, _ = one_line_error({"boxes": columns(v=[1, 2, 3])})
    assert line.startswith("scene.layers.0.boxes: ")
    assert "columns differ in length" in line and "'fields.v': 3" in line


def test_a_join_without_box_fields_is_an_error(tmp_path: Path) -> None:
    """A join on boxes that have no fields: a one-line error that says to give them fields."""
    (tmp_path / "t.csv").write_text("id,kind\nb0,a\n")
    join = {"path": "t.csv", "column": "id"}
    line, _ = one_line_error({"boxes": columns(), "join": join}, tmp_path)
    assert line.endswith("join needs a box field to join on: give the boxes fields")


def test_a_text_value_in_a_numeric_mapping_names_the_box() -> None:
    """v 'tall' in a height mapping: an error naming the field and box 2."""
    line, field = one_line_error({"boxes": columns(v=[1, "tall", 3, 4]), "height": {"field": "v"}})
    assert "field 'v' is numeric but box 2 holds 'tall'" in line and field == ("height", "field")


# --- render ------------------------------------------------------------------------------------


def test_mapped_colours_equal_to_explicit_ones_render_the_same_bytes(backend: str) -> None:
    """The boxes coloured by kind through a palette of their explicit colours render the image
    of the same boxes with those colours given per box, bit for bit."""
    explicit = records()
    for box in explicit:
        box["color"] = COLOURS[box["fields"]["kind"]]
    mapped = boxes_pipeline(records())
    mapped["scene"]["layers"][0]["color"] = CATEGORICAL | {"palette": COLOURS}
    first = mfpipe.render(boxes_pipeline(explicit), backend).image
    second = mfpipe.render(mapped, backend).image
    assert np.array_equal(first, second)
    assert len(np.unique(first[..., :3].reshape(-1, 3), axis=0)) > 3  # boxes, ground, shading
