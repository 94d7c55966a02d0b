"""Data in memory as pipelines and layers: a mesh (a trimesh.Trimesh, or (vertices, faces)
arrays) drawn as a mesh file is (the built-in city's effects and auto camera around it, z up as
in mfpipe's world), and a geopandas.GeoDataFrame as an extrude layer (extrude()).

Pipelines are files and plain data, so the data is written once, as PLY or GeoPackage (which
keeps the frame's CRS, read as a file's), to a folder of this process's own (removed when it
exits), under a name made of its content's hash: the same data is one file, and
Renderer.update re-reads it like any file.
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from mfpipe.errors import PipelineError

SOURCE = "<mesh>"
"""How errors name an in-memory mesh."""
SOURCE_FRAME = "<GeoDataFrame>"
"""How errors name an in-memory GeoDataFrame."""

_FOLDER: list[tempfile.TemporaryDirectory[str]] = []
"""The process's folder of in-memory data files, made on first use (removed at exit by its
finaliser)."""


def _folder() -> Path:
    """The process's folder of in-memory data files."""
    if not _FOLDER:
        _FOLDER.append(tempfile.TemporaryDirectory(prefix="mfpipe-in-memory-"))
    return Path(_FOLDER[0].name)


def is_mesh_data(source: object) -> bool:
    """Whether source is a trimesh.Trimesh or a (vertices, faces) pair of arrays."""
    if type(source).__module__.startswith("trimesh") and hasattr(source, "faces"):
        return True
    return (
        isinstance(source, tuple)
        and len(source) == 2
        and all(isinstance(part, np.ndarray | list) for part in source)
    )


def _arrays(source: Any) -> tuple[np.ndarray, np.ndarray]:
    """The vertices (n, 3) float and faces (m, 3) int of a mesh; a PipelineError otherwise."""
    vertices, faces = (source.vertices, source.faces) if hasattr(source, "faces") else source
    try:
        vertices = np.asarray(vertices, np.float64)
        faces = np.asarray(faces)
    except (TypeError, ValueError) as exc:
        raise PipelineError(SOURCE, [f"(mesh): not numeric arrays: {exc}"]) from None
    problems = []
    if vertices.ndim != 2 or vertices.shape[1] != 3 or not np.isfinite(vertices).all():
        problems.append(f"(mesh): vertices must be finite, shape (n, 3), not {vertices.shape}")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.size == 0:
        problems.append(f"(mesh): faces must be shape (m, 3), m > 0, not {faces.shape}")
    elif not np.issubdtype(faces.dtype, np.integer):
        problems.append(f"(mesh): faces must be vertex indices (integers), not {faces.dtype}")
    elif faces.min() < 0 or faces.max() >= len(vertices):
        problems.append(f"(mesh): face indices must be in 0..{len(vertices) - 1}")
    if problems:
        raise PipelineError(SOURCE, problems)
    return vertices, faces.astype(np.int64)


def mesh_file(source: Any) -> Path:
    """The PLY file of an in-memory mesh (written on first use; the same mesh, the same file)."""
    import trimesh

    vertices, faces = _arrays(source)
    data = trimesh.Trimesh(vertices, faces, process=False).export(file_type="ply")
    if not isinstance(data, bytes):  # binary PLY: trimesh returns bytes
        raise TypeError(f"trimesh exported PLY as {type(data).__name__}, not bytes")
    path = _folder() / f"mesh-{hashlib.sha256(data).hexdigest()[:16]}.ply"
    if not path.exists():
        path.write_bytes(data)
    return path


def _geodataframe(frame: Any) -> None:
    """A TypeError unless frame is a geopandas.GeoDataFrame."""
    if not (type(frame).__module__.startswith("geopandas") and hasattr(frame, "geometry")):
        raise TypeError(
            f"mfpipe.extrude takes a geopandas.GeoDataFrame, not {type(frame).__name__}"
        )


def frame_file(frame: Any) -> Path:
    """The GeoPackage of a GeoDataFrame, its CRS kept (written on first use; the same frame,
    the same file)."""
    import shapely

    _geodataframe(frame)
    digest = hashlib.sha256(frame.crs.to_wkt().encode() if frame.crs is not None else b"")
    digest.update(frame.drop(columns=frame.geometry.name).to_csv().encode())
    digest.update(b"".join(shapely.to_wkb(frame.geometry.values, hex=False)))
    path = _folder() / f"frame-{digest.hexdigest()[:16]}.gpkg"
    if not path.exists():
        written = path.with_suffix(".part.gpkg")
        frame.to_file(written, driver="GPKG", engine="pyogrio")
        written.replace(path)
    return path


def _mapping(frame: Any, value: Any, what: str) -> Any:
    """A column name as the mapping of that field (colour: a colormap for numbers, one colour
    per category otherwise); any other value (a number, a colour, a mapping) as it is."""
    if not isinstance(value, str) or (what == "color" and value.startswith("#")):
        return value
    if value not in frame.columns:
        columns = ", ".join(str(c) for c in frame.columns if c != frame.geometry.name)
        raise PipelineError(SOURCE_FRAME, [f"{what}: no column {value!r}; the columns: {columns}"])
    from pandas.api.types import is_numeric_dtype

    if what == "color" and not is_numeric_dtype(frame[value].dtype):
        return {"field": value, "colormap": "categorical"}
    return {"field": value}


def extrude(frame: Any, height: Any = 1.0, color: Any = (0.25, 0.5, 0.75), **options: Any) -> dict:
    """An extrude layer of a geopandas.GeoDataFrame's polygons, for a pipeline's scene.layers:
    its CRS is used as a file's (none: lon/lat). height and color: a column's name (a mapping
    of it), a value, or a mapping dict; options: the layer's other fields (base, projection,
    join, ...).

    >>> layer = mfpipe.extrude(countries, height="pop_est", color="continent")  # doctest: +SKIP
    >>> mfpipe.render({"scene": {"layers": [layer]}})  # doctest: +SKIP
    """
    path = frame_file(frame)
    height, color = _mapping(frame, height, "height"), _mapping(frame, color, "color")
    return {"type": "extrude", "path": str(path), "height": height, "color": color, **options}
