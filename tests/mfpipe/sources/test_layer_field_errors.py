"""Which layer field a source's error is about (`mfpipe validate` names it)."""

from __future__ import annotations

from pathlib import Path

import pytest

from mfpipe import SceneError
from tests.mfpipe.sources.building import (
    GEOJSON,
    build,
    write_csv,
)

# --- which layer field an error is about (`mfpipe validate` names it) ---------------------------


def field_of(spec: dict, base: Path) -> tuple[tuple, str]:
    """The field and message of the SceneError that building the layer spec raises."""
    with pytest.raises(SceneError) as info:
        build(spec, base)
    return info.value.field, str(info.value)


def test_scene_errors_name_the_layer_field_they_are_about(tmp_path: Path) -> None:
    """Each source's errors carry the field inside the layer; the message is as before."""
    csv = write_csv(tmp_path / "p.csv", "path,x,y,price\na,0,0,1\nb,1,1,2")
    (tmp_path / "bad.csv").write_bytes(b"x,y\ncaf\xe9,1\n")
    (tmp_path / "dir").mkdir()
    (tmp_path / "dir" / "f.txt").write_text("x\n")
    voronoi = {"type": "voronoi", "points": {"type": "csv", "path": str(csv)}}
    treemap = {"type": "treemap", "source": {"type": "csv", "path": str(csv)}, "area": None}
    cases = [
        (voronoi | {"color": {"field": "cost"}}, ("color", "field"), "no field 'cost'"),
        (voronoi | {"height": {"field": "path"}}, ("height", "field"), "'path' is numeric"),
        ({**voronoi, "points": {"type": "csv", "path": str(csv), "y": "north"}},
         ("points", "y"), "no field 'north'"),
        ({**voronoi, "points": {"type": "csv", "path": str(tmp_path / "bad.csv")}},
         ("points", "path"), "cannot be read as a UTF-8 CSV file"),
        (treemap | {"area": "price", "height": {"field": "size"}}, ("height", "field"),
         "no field 'size'"),
        (treemap | {"source": {"type": "csv", "path": str(csv), "path_column": "file"}},
         ("source", "path_column"), "no field 'file'"),
        (treemap | {"source": {"type": "directory", "path": str(tmp_path / "dir")},
                    "color": {"field": "owner"}}, ("color", "field"), "no field 'owner'"),
        (treemap | {"source": {"type": "json", "path": str(csv)}}, ("source", "path"),
         "cannot be read as JSON"),
        ({"type": "extrude", "path": str(csv)}, ("path",), "has no geometry column"),
        ({"type": "extrude", "path": str(GEOJSON), "join": {"path": str(csv), "column": "key"}},
         ("join", "column"), "no field 'key'"),
        ({"type": "mesh", "path": str(csv)}, ("path",), "cannot be read as a mesh"),
    ]  # fmt: skip
    for spec, field, message in cases:
        got, text = field_of(spec, tmp_path)
        assert (got, message in text) == (field, True), (spec, got, text)
