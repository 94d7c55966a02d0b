"""Data in memory (a trimesh.Trimesh, (vertices, faces) arrays, a geopandas.GeoDataFrame)
renders as its file does."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
import trimesh

import mfpipe
from mfpipe import PipelineError
from mfpipe.in_memory import mesh_file

SMALL = {"frames": 2, "size": "40x30"}


def test_a_trimesh_renders_as_its_ply_file(tmp_path: Path, backend: str) -> None:
    """mfpipe.render(mesh) is mfpipe.render("mesh.ply") (z up, the city's effects and camera)."""
    mesh = trimesh.creation.annulus(r_min=1.0, r_max=2.0, height=0.5)
    mesh.export(tmp_path / "ring.ply")
    from_file = mfpipe.render(tmp_path / "ring.ply", backend, **SMALL)
    in_memory = mfpipe.render(mesh, backend, **SMALL)
    assert np.array_equal(in_memory.image, from_file.image)


def test_vertex_and_face_arrays_are_a_mesh(backend: str) -> None:
    """(vertices, faces) arrays are the same mesh as the Trimesh made of them."""
    mesh = trimesh.creation.icosphere(subdivisions=1)
    arrays = mfpipe.render((mesh.vertices, mesh.faces), backend, **SMALL)
    assert np.array_equal(arrays.image, mfpipe.render(mesh, backend, **SMALL).image)


def test_the_same_mesh_is_one_file() -> None:
    """Rendering a mesh again writes nothing new; another mesh is another file."""
    box = trimesh.creation.box()
    assert mesh_file(box) == mesh_file((box.vertices.copy(), box.faces.copy()))
    assert mesh_file(box) != mesh_file(trimesh.creation.box(extents=(1, 2, 3)))


@pytest.mark.parametrize(
    ("vertices", "faces", "said"),
    [
        (np.zeros((3, 2)), [[0, 1, 2]], "vertices must be finite, shape (n, 3), not (3, 2)"),
        ([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]], [[0, 1, 2]], "vertices must be finite"),
        (np.eye(3), np.zeros((0, 3), int), "faces must be shape (m, 3), m > 0"),
        (np.eye(3), [[0, 1, 3]], "face indices must be in 0..2"),
        (np.eye(3), [[0.0, 1.0, 2.0]], "faces must be vertex indices (integers)"),
    ],
)
def test_bad_arrays_are_one_line_each(vertices: object, faces: object, said: str) -> None:
    """Arrays that are no mesh: a PipelineError naming what is wrong, before any rendering."""
    with pytest.raises(PipelineError) as info:
        mfpipe.load((np.asarray(vertices), np.asarray(faces)))
    assert any(said in issue for issue in info.value.issues), info.value.issues


def districts(crs: str | None = "EPSG:32618") -> Any:
    """Three square districts 1 km apart in UTM zone 18N (Montréal's), with a numeric and a
    text column."""
    import geopandas

    squares = [
        shapely.box(600_000 + 1500 * i, 5_040_000, 601_000 + 1500 * i, 5_041_000) for i in range(3)
    ]
    return geopandas.GeoDataFrame(
        {"votes": [120.0, 300.0, 80.0], "winner": ["a", "b", "a"]}, geometry=squares, crs=crs
    )


def scene(layer: dict) -> dict:
    """A pipeline of one layer, small and quick."""
    effects = [{"type": "antialiasing"}]
    return {
        "scene": {"layers": [layer]},
        "effects": effects,
        "frames": 2,
        "output": {"size": [40, 30]},
    }


def test_a_geodataframe_renders_as_its_file(tmp_path: Path, backend: str) -> None:
    """mfpipe.extrude(frame, height=, color=) is the extrude layer of the same data in a file
    (its CRS, UTM here, used as the file's): the same image; a text colour column is mapped
    by category, a numeric one by the colormap."""
    frame = districts()
    frame.to_file(tmp_path / "districts.gpkg", engine="pyogrio")
    layer = mfpipe.extrude(frame, height="votes", color="winner")
    assert layer["height"] == {"field": "votes"}
    assert layer["color"] == {"field": "winner", "colormap": "categorical"}
    assert mfpipe.extrude(frame, color="votes")["color"] == {"field": "votes"}
    on_file = {**layer, "path": str(tmp_path / "districts.gpkg")}
    in_memory = mfpipe.render(scene(layer), backend)
    assert np.array_equal(in_memory.image, mfpipe.render(scene(on_file), backend).image)


def test_a_geodataframe_keeps_its_crs() -> None:
    """The frame's CRS places it: the same districts in UTM and in lon/lat (EPSG:4326) build
    the same prisms within a few centimetres; the same frame is one file."""
    from mfpipe.sources import build_layer

    utm = districts()
    lonlat = utm.to_crs("EPSG:4326")
    built = [build_layer(validate_layer(mfpipe.extrude(f, height=50.0))) for f in (utm, lonlat)]
    assert np.allclose(built[0].positions, built[1].positions, atol=0.05)
    assert mfpipe.extrude(utm)["path"] == mfpipe.extrude(districts())["path"]
    assert mfpipe.extrude(utm)["path"] != mfpipe.extrude(lonlat)["path"]


def validate_layer(layer: dict) -> Any:
    """The validated layer model of a layer dict."""
    return mfpipe.load(scene(layer)).scene.layers[0]


def test_a_missing_column_or_a_table_is_one_clear_error() -> None:
    """A column the frame lacks is named with the frame's columns; a plain table is refused."""
    with pytest.raises(PipelineError, match=r"height: no column 'vote'; the columns: votes"):
        mfpipe.extrude(districts(), height="vote")
    with pytest.raises(TypeError, match=r"takes a geopandas\.GeoDataFrame, not DataFrame"):
        mfpipe.extrude(districts().drop(columns="geometry"))
