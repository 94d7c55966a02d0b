"""Maps of real and synthetic geodata: the Natural Earth world under Equal Earth and islands
across ±180° under auto Lambert azimuthal equal-area keep every polygon in one piece of the map;
joins for voronoi and treemap layers; treemap area scales; lines only for text files."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
import shapely
from pydantic import TypeAdapter
from pyproj import Transformer

from mfpipe import PipelineError, SceneError, load, render
from mfpipe.loader import validate
from mfpipe.prepare import face_normals
from mfpipe.sources import DataWarning, Triangles, build_layer
from mfpipe.sources.extrude import read_extrusion
from mfpipe.sources.projection import LONLAT, project, scene_crs
from mfpipe_schemas.layers import Layer

LAYER = TypeAdapter(Layer)
WORLD = Path(__file__).parents[3] / "examples" / "data" / "naturalearth_lowres.shp"
MAX_SHARE = 0.6
"""No polygon's projected bounding box spans more than this share of the map's width (a polygon
drawn across the seam instead of cut there spans nearly all of it); Antarctica, which runs
around the pole along the whole bottom edge, is the one exception. Polygons are the parts of
multipolygons: Russia's and Fiji's cut pieces lie at both edges of a map centred on 0°."""


def layer(spec: dict, base: Path | None = None) -> object:
    """A validated layer model (paths relative to base)."""
    return LAYER.validate_python(spec, context={"base_dir": base})


def built(spec: dict, base: Path | None = None) -> tuple[Triangles, str]:
    """One layer built, and the data notes it gave, one per line."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        tri = build_layer(layer(spec, base))
    return tri, "\n".join(str(w.message) for w in caught if w.category is DataWarning)


def polygon_boxes(spec: dict) -> tuple[np.ndarray, np.ndarray, object]:
    """(P, 4) projected bounds of each polygon (the parts of multipolygons) of an extrude
    layer, (P,) the feature each belongs to, and the scene's CRS."""
    extrusion = read_extrusion(layer(spec))
    crs = scene_crs([extrusion.request])
    placed = project(extrusion.polygons.geometries, LONLAT, crs, "test")
    parts, owner = shapely.get_parts(placed, return_index=True)
    return shapely.bounds(parts), owner, crs


def span(tri: Triangles) -> tuple[np.ndarray, np.ndarray]:
    """The minimum and maximum x, y of a layer's triangles."""
    flat = tri.positions.reshape(-1, 3)[:, :2]
    return flat.min(axis=0), flat.max(axis=0)


def test_world_map_has_equal_earth_extent_and_no_polygon_across_it() -> None:
    """Natural Earth's 177 countries under auto: Equal Earth's width (±180° at the equator,
    pyproj) and height (Antarctica at -90°, the north down to Greenland's 83.6°), and no
    country wider than MAX_SHARE of the map (Fiji, Russia and Antarctica cross ±180°)."""
    to_map = Transformer.from_crs(
        LONLAT, "+proj=eqearth +lon_0=0 +datum=WGS84 +units=m", always_xy=True
    )
    half_width = to_map.transform(180.0, 0.0)[0]
    south = to_map.transform(0.0, -90.0)[1]
    assert half_width == pytest.approx(17.24e6, rel=1e-3)
    assert south == pytest.approx(-8.39e6, rel=1e-3)
    spec = {"type": "extrude", "path": str(WORLD), "height": 1000.0}
    tri, notes = built(spec)
    low, high = span(tri)
    assert tri.objects == 177 and "repaired 2 invalid polygons" in notes
    lonlat = shapely.get_coordinates(read_extrusion(layer(spec)).polygons.geometries)
    expected = np.column_stack(to_map.transform(lonlat[:, 0], lonlat[:, 1]))
    assert low == pytest.approx(expected.min(axis=0), rel=1e-6)
    assert high == pytest.approx(expected.max(axis=0), rel=1e-6)
    assert low[0] < -0.98 * half_width and high[0] > 0.98 * half_width  # Fiji, Russia
    assert low[1] == pytest.approx(south, rel=1e-6) and 0.9 * -south < high[1] < -south
    boxes, owner, crs = polygon_boxes(spec)
    assert crs.coordinate_operation.method_name == "Equal Earth"
    widths = (boxes[:, 2] - boxes[:, 0]) / (high[0] - low[0])
    names = np.array([r["name"] for r in read_extrusion(layer(spec)).polygons.records])[owner]
    assert sorted(set(names[widths > MAX_SHARE])) == ["Antarctica"]
    for name in ("Fiji", "Russia"):  # cut at the seam: pieces at both edges, each narrow
        pieces = boxes[names == name]
        assert pieces[:, 0].min() < -0.7 * half_width and pieces[:, 2].max() > 0.7 * half_width


FIJI_LIKE = [  # islands at 179°E and 179°W, and one drawn across ±180° unsplit
    shapely.box(178.8, -18.2, 179.3, -17.6),
    shapely.box(-179.4, -17.1, -178.9, -16.6),
    shapely.Polygon([(179.8, -16.4), (-179.8, -16.4), (-179.8, -16.1), (179.8, -16.1)]),
]


def write_fiji(path: Path) -> Path:
    """The Fiji-like islands as a GeoJSON file."""
    features = [
        {"type": "Feature", "properties": {"n": k}, "geometry": json.loads(shapely.to_geojson(g))}
        for k, g in enumerate(FIJI_LIKE)
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def test_islands_across_the_antimeridian_make_a_small_map_centred_at_180(tmp_path: Path) -> None:
    """Auto takes Lambert azimuthal equal-area centred at 180°: the map is about 120 km wide
    (under 1000 km, where planar degrees or a Greenwich centre give the world's width), and no
    island spans more than MAX_SHARE of it."""
    spec = {"type": "extrude", "path": str(write_fiji(tmp_path / "fiji.geojson"))}
    boxes, _, crs = polygon_boxes(spec)
    operation = crs.coordinate_operation
    assert operation.method_name == "Lambert Azimuthal Equal Area"
    lon0 = next(p.value for p in operation.params if "longitude" in p.name.lower())
    assert abs(abs(lon0) - 180.0) < 0.05  # the circular mean of the coordinates
    tri, notes = built(spec)
    low, high = span(tri)
    width = high[0] - low[0]
    assert notes == "" and 50e3 < width < 1000e3 and high[1] - low[1] < 1000e3
    assert ((boxes[:, 2] - boxes[:, 0]) < MAX_SHARE * width).all()


def test_islands_across_the_antimeridian_render_on_both_backends(
    tmp_path: Path, backend: str
) -> None:
    path = write_fiji(tmp_path / "fiji.geojson")
    pipeline = {
        "scene": {"layers": [{"type": "extrude", "path": str(path), "height": 5000.0}]},
        "effects": [],
        "frames": 2,
        "output": {"size": [64, 36], "path": str(tmp_path / "out.png")},
    }
    with pytest.warns(UserWarning, match="nothing varies per frame: planning n = 1"):
        result = render(validate(pipeline), backend=backend)
    assert result.image[..., :3].std() > 0.05


# --- joins ------------------------------------------------------------------------------------


def test_voronoi_join_maps_a_joined_field_and_counts_unmatched_points(tmp_path: Path) -> None:
    """Heights come from the table's field, matched on a point column; a point without a row
    stands at range[0] and is counted, as is the table's row without a point."""
    (tmp_path / "t.tsv").write_text("code\tvalue\na\t10\nb\t20\nz\t5\n")
    spec = {
        "type": "voronoi",
        "points": {"type": "inline", "x": [0, 10, 0], "y": [0, 0, 10],
                   "fields": {"code": ["a", "b", "c"]}},
        "join": {"path": "t.tsv", "column": "code"},
        "height": {"field": "value", "range": [1, 3]},
    }  # fmt: skip
    tri, notes = built(spec, tmp_path)
    assert "1 of 3 points have no row in" in notes and "(code 'c')" in notes
    assert "1 rows match no point" in notes and "(code 'z')" in notes
    assert set(np.round(tri.positions[..., 2].max(axis=1), 9)) >= {1.0, 3.0}


def test_treemap_join_on_a_directory_leaf_field(tmp_path: Path) -> None:
    """A folder's leaves join a table on their name: the table's field (not a folder field)
    gives the areas; a file without a row gets no area and is counted."""
    root = tmp_path / "tree"
    root.mkdir()
    for name in ("a.py", "b.py", "c.py"):
        (root / name).write_text("x\n")
    (tmp_path / "owners.csv").write_text("name,weight\na.py,3\nb.py,1\n")
    spec = {"type": "treemap", "source": {"type": "directory", "path": str(root)},
            "area": "weight", "join": {"path": "owners.csv", "column": "name"},
            "padding": 0.0, "level_height": 0.0}  # fmt: skip
    tri, notes = built(spec, tmp_path)
    assert tri.objects == 2 and "1 of 3 leaves have no row in" in notes
    areas = top_areas(tri)
    assert sorted(areas) == pytest.approx([1250.0] * 2 + [3750.0] * 2)  # two faces per top


@pytest.mark.parametrize("kind", ["voronoi", "treemap"])
def test_duplicate_join_key_is_an_error_naming_it(tmp_path: Path, kind: str) -> None:
    (tmp_path / "t.csv").write_text("k,v\nx,1\ny,2\nx,3\n")
    (tmp_path / "tree.csv").write_text("path,k\nx,x\ny,y\n")
    join = {"path": "t.csv", "column": "k"}
    if kind == "voronoi":
        points = {"type": "inline", "x": [0, 1], "y": [0, 1], "fields": {"k": ["x", "y"]}}
        spec = {"type": kind, "points": points, "join": join}
    else:
        spec = {"type": kind, "source": {"type": "csv", "path": "tree.csv"}, "area": None,
                "join": join}  # fmt: skip
    with pytest.raises(SceneError, match=r"key 'x' of column 'k' appears twice \(row 1"):
        built(spec, tmp_path)


# --- treemap areas and lines ------------------------------------------------------------------


def top_areas(tri: Triangles) -> np.ndarray:
    """Areas of the upward faces (two triangles per box top)."""
    up = face_normals(tri.positions)[:, 2] > 0.999
    edges = tri.positions[up, 1:] - tri.positions[up, :1]
    return 0.5 * np.linalg.norm(np.cross(edges[:, 0], edges[:, 1]), axis=1)


def big_file_share(tmp_path: Path, area: object) -> float:
    """Share of the map that one 300 MB file takes beside twenty files of 10 kB."""
    rows = ["path,size", "big.bin,300000000"] + [f"src/f{k}.py,10000" for k in range(20)]
    (tmp_path / "t.csv").write_text("\n".join(rows) + "\n")
    spec = {"type": "treemap", "source": {"type": "csv", "path": "t.csv"}, "area": area,
            "height": {"field": "size", "range": [1, 2]}, "padding": 0.0,
            "level_height": 0.0}  # fmt: skip
    tri, _ = built(spec, tmp_path)
    up = face_normals(tri.positions)[:, 2] > 0.999
    tall = tri.positions[up, :, 2].mean(axis=1) > 1.5
    areas = top_areas(tri)
    return float(areas[tall].sum() / areas.sum())


@pytest.mark.parametrize(
    ("area", "low", "high"),
    [
        ("size", 0.99, 1.0),  # the old form: linear
        ({"field": "size"}, 0.99, 1.0),
        ({"field": "size", "scale": "sqrt"}, 0.89, 0.9),  # 17 321 / (17 321 + 20 * 100)
        ({"field": "size", "scale": "log"}, 0.09, 0.1),  # 8.48 / (8.48 + 20 * 4.0)
    ],
)
def test_area_scale_shrinks_one_huge_file(
    tmp_path: Path, area: object, low: float, high: float
) -> None:
    assert low < big_file_share(tmp_path, area) < high


def test_log_area_gives_an_empty_file_no_area_and_counts_missing(tmp_path: Path) -> None:
    """log10(1 + 0) = 0: an empty file is not drawn, like a missing size; both are counted."""
    (tmp_path / "t.csv").write_text("path,size\na,0\nb,\nc,99\nd,9\n")
    spec = {"type": "treemap", "source": {"type": "csv", "path": "t.csv"},
            "area": {"field": "size", "scale": "log"}, "padding": 0.0,
            "level_height": 0.0}  # fmt: skip
    tri, notes = built(spec, tmp_path)
    assert tri.objects == 2 and "2 of 4 leaves have zero or missing area 'size'" in notes
    assert sorted(top_areas(tri)) == pytest.approx([10000 / 6] * 2 + [10000 / 3] * 2)


def test_bad_area_scale_is_a_one_line_schema_error() -> None:
    spec = {"type": "treemap", "source": {"type": "csv", "path": __file__},
            "area": {"field": "size", "scale": "cubic"}}  # fmt: skip
    with pytest.raises(PipelineError) as info:
        load({"scene": {"layers": [spec]}})
    assert info.value.issues == [
        "scene.layers.0.area.scale: Input should be 'linear', 'sqrt' or 'log'"
    ]


def test_lines_are_counted_in_text_files_only(tmp_path: Path) -> None:
    """A file with a NUL byte in its first 8000 bytes (git's test) has no lines: with area
    lines it is not drawn, and the binary files are counted; a NUL after them is text."""
    (tmp_path / "a.py").write_text("x = 1\n" * 4)
    (tmp_path / "blob.bin").write_bytes(b"\x00\x01\n" * 5000)
    (tmp_path / "late.txt").write_bytes(b"y\n" * 4000 + b"\x00")  # the NUL at byte 8000
    spec = {"type": "treemap", "source": {"type": "directory", "path": str(tmp_path)},
            "area": "lines", "padding": 0.0, "level_height": 0.0}  # fmt: skip
    tri, notes = built(spec)
    assert tri.objects == 2
    assert "1 of 3 files are binary (a NUL byte in their first 8000 bytes)" in notes
    shares = np.array([4, 4001]) / 4005  # two faces per top; the NUL is an unterminated line
    assert sorted(top_areas(tri)) == pytest.approx(np.repeat(5000 * shares, 2))


def test_pacific_airports_make_one_map_across_the_antimeridian() -> None:
    """The airports example (134.5°E across ±180° to 130°W, its boundary split at ±180°): one
    map of about 9 000 km, not the world's 34 000, and no face wider than a tenth of it."""
    model = load(Path(__file__).parents[3] / "examples" / "airports.yaml").scene.layers[0]
    with pytest.warns(DataWarning, match="3 of 290 values of 'state' are missing"):
        tri = build_layer(model)
    low, high = span(tri)
    assert tri.objects == 290 and 8000e3 < high[0] - low[0] < 10000e3
    corners = tri.positions[:, :, :2]
    assert (np.ptp(corners[:, :, 0], axis=1) < 0.1 * (high[0] - low[0])).all()
