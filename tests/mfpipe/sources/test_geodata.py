"""Geodata: every vector format reads to the same polygons, joins from TSV and Parquet, and the
projections (auto, EPSG, none) put lon/lat data on the ground in metres, across ±180° too."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import geopandas
import numpy as np
import pandas
import pytest
import shapely
from pydantic import TypeAdapter
from pyproj import CRS, Geod

from mfpipe import SceneError, render
from mfpipe.errors import PipelineError
from mfpipe.loader import validate
from mfpipe.sources import DataWarning, Triangles, build_layer, build_layers
from mfpipe.sources.projection import LONLAT, auto_crs, centre, project, to_lonlat
from mfpipe.sources.vector import read_polygons
from mfpipe_schemas.layers import Layer

LAYER = TypeAdapter(Layer)
GEOD = Geod(ellps="WGS84")
SQUARE = shapely.Polygon([(-73.6, 45.5), (-73.5, 45.5), (-73.5, 45.6), (-73.6, 45.6)])
HOLED = shapely.Polygon(
    [(-73.4, 45.5), (-73.2, 45.5), (-73.2, 45.7), (-73.4, 45.7)],
    [[(-73.35, 45.55), (-73.35, 45.65), (-73.25, 45.65), (-73.25, 45.55)]],
)
ISLANDS = shapely.MultiPolygon(
    [
        shapely.Polygon([(-73.1, 45.5), (-73.0, 45.5), (-73.0, 45.55)]),
        shapely.Polygon([(-73.1, 45.6), (-73.0, 45.6), (-73.0, 45.65)]),
    ]
)


def layers(specs: list[dict], base: Path | None = None) -> list:
    """Validated layer models of layer dicts (paths relative to base)."""
    return [LAYER.validate_python(spec, context={"base_dir": base}) for spec in specs]


def quiet(specs: list[dict], base: Path | None = None) -> list[Triangles]:
    """The layers built together as one scene; fails on any data note."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        return build_layers(layers(specs, base))


def noted(spec: dict, base: Path | None = None) -> tuple[Triangles, str]:
    """One layer built, and the data notes it gave, one per line."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        tri = build_layer(layers([spec], base)[0])
    return tri, "\n".join(str(w.message) for w in caught if w.category is DataWarning)


def extent(tri: Triangles) -> np.ndarray:
    """The x and y spans of a layer's triangles, world units."""
    flat = tri.positions.reshape(-1, 3)
    return flat.max(axis=0)[:2] - flat.min(axis=0)[:2]


def frame(geometries: list, **fields: list) -> geopandas.GeoDataFrame:
    """A lon/lat GeoDataFrame of the geometries and fields."""
    return geopandas.GeoDataFrame(fields, geometry=geometries, crs="EPSG:4326")


def write_geojson(path: Path, geometries: list, **fields: list) -> Path:
    """A GeoJSON FeatureCollection written by hand (not by GDAL), with the fields."""
    features = [
        {
            "type": "Feature",
            "geometry": json.loads(shapely.to_geojson(g)),
            "properties": {k: v[i] for k, v in fields.items()},
        }
        for i, g in enumerate(geometries)
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def write_topojson(path: Path, objects: dict[str, list[list[tuple[float, float]]]]) -> Path:
    """A TopoJSON Topology: one object per name, one polygon (one arc, its ring) per ring."""
    arcs, topo = [], {}
    for name, rings in objects.items():
        geometries = []
        for ring in rings:
            geometries.append(
                {
                    "type": "Polygon",
                    "arcs": [[len(arcs)]],
                    "properties": {"name": f"{name}{len(arcs)}"},
                }
            )
            arcs.append([list(p) for p in ring])
        topo[name] = {"type": "GeometryCollection", "geometries": geometries}
    path.write_text(json.dumps({"type": "Topology", "arcs": arcs, "objects": topo}))
    return path


def small_pipeline(layer: dict) -> dict:
    """A quick pipeline around one layer: 2 anti-aliased frames, 64x48."""
    return {
        "scene": {"layers": [layer]},
        "frames": 2,
        "effects": [{"type": "antialiasing"}],
        "output": {"size": [64, 48]},
    }


# --- formats -----------------------------------------------------------------------------------

FORMATS = {"ESRI Shapefile": "shp", "GPKG": "gpkg", "FlatGeobuf": "fgb", "GeoJSON": "gdal.json"}


@pytest.mark.parametrize("driver", list(FORMATS))
def test_every_format_reads_to_the_same_polygons_and_fields(tmp_path: Path, driver: str) -> None:
    """A file written by GDAL (Shapefile, GeoPackage, FlatGeobuf) reads to the same polygons
    (holes, islands) and fields as the same features in GeoJSON, and extrudes to the same
    prisms; GDAL's GeoJSON (a .json file) goes through mfpipe's own reader and agrees too."""
    geometries, names, votes = [SQUARE, HOLED, ISLANDS], ["a", "b", "c"], [10, 20, 30]
    reference = read_polygons(
        write_geojson(tmp_path / "ref.geojson", geometries, name=names, v=votes)
    )
    path = tmp_path / f"districts.{FORMATS[driver]}"
    frame(geometries, name=names, v=votes).to_file(path, driver=driver)
    got = read_polygons(path)
    order = np.argsort([r["name"] for r in got.records])  # FlatGeobuf sorts by its index
    got = type(got)(got.geometries[order], [got.records[k] for k in order], got.numbers, got.crs)
    assert got.crs is not None and got.crs.equals(LONLAT)
    assert shapely.equals(got.geometries, reference.geometries).all()  # multi- or not
    for ours, theirs in zip(got.geometries, reference.geometries, strict=True):  # bit for bit
        assert np.array_equal(
            *(np.unique(shapely.get_coordinates(g), axis=0) for g in (ours, theirs))
        )
    assert [(r["name"], r["v"]) for r in got.records] == list(zip(names, votes, strict=True))
    spec = {"height": {"field": "v", "range": [10, 100]}, "type": "extrude"}
    ours, theirs = quiet(
        [spec | {"path": str(tmp_path / "ref.geojson")}, spec | {"path": str(path)}]
    )
    assert ours.objects == theirs.objects == 3
    assert np.allclose(np.sort(ours.positions.reshape(-1), axis=None),
                       np.sort(theirs.positions.reshape(-1), axis=None), atol=1e-6)  # fmt: skip


def test_topojson_renders_instead_of_failing_as_not_geojson(tmp_path: Path, backend: str) -> None:
    """A TopoJSON file goes through GDAL's TopoJSON driver: it renders on every backend."""
    path = write_topojson(tmp_path / "states.topojson", {"states": [
        [(-73.6, 45.5), (-73.5, 45.5), (-73.5, 45.6), (-73.6, 45.6), (-73.6, 45.5)],
        [(-73.45, 45.5), (-73.35, 45.5), (-73.4, 45.6), (-73.45, 45.5)],
    ]})  # fmt: skip
    result = render(validate(small_pipeline({"type": "extrude", "path": str(path), "height": 800})),
                    backend=backend)  # fmt: skip
    assert read_polygons(path).records[1]["name"] == "states1"
    assert result.image[..., :3].std() > 0.05  # the two prisms are in the picture


def test_multi_layer_file_asks_for_its_layer(tmp_path: Path) -> None:
    """A TopoJSON with two objects (like states and counties): an error names both; layer: picks."""
    ring = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 0.0)]
    path = write_topojson(tmp_path / "us.json", {"states": [ring], "counties": [ring, ring]})
    with pytest.raises(SceneError, match=r"has 2 layers .*counties.*; name one with layer:"):
        build_layer(layers([{"type": "extrude", "path": str(path)}])[0])
    chosen = quiet([{"type": "extrude", "path": str(path), "layer": "counties"}])[0]
    assert chosen.objects == 2


@pytest.mark.parametrize("suffix", ["tsv", "parquet"])
def test_join_from_tsv_or_parquet_gives_the_csv_fields(tmp_path: Path, suffix: str) -> None:
    """The same join table as CSV, TSV and Parquet colours and lifts the features alike."""
    write_geojson(tmp_path / "d.geojson", [SQUARE, HOLED], key=["a", "b"])
    table = pandas.DataFrame({"key": ["a", "b"], "votes": [5.0, 50.0]})
    table.to_csv(tmp_path / "t.csv", index=False)
    if suffix == "tsv":
        table.to_csv(tmp_path / "t.tsv", index=False, sep="\t")
    else:
        table.to_parquet(tmp_path / "t.parquet")
    height = {"field": "votes", "range": [100, 900]}
    spec = {"type": "extrude", "path": "d.geojson", "height": height}
    via_csv, other = (
        quiet([spec | {"join": {"path": f"t.{s}", "column": "key"}}], tmp_path)[0]
        for s in ("csv", suffix)
    )
    assert np.array_equal(via_csv.positions, other.positions)
    assert via_csv.positions[..., 2].max() == 900.0  # 1..9 m on 38 km would be noted as flat


# --- projections -------------------------------------------------------------------------------


def test_circular_mean_centres_data_across_the_antimeridian() -> None:
    """179° and -179° average to ±180°, not to 0° (the other side of the Earth)."""
    lon0, lat0 = centre(np.array([[179.0, 50.0], [-179.0, 54.0]]))
    assert abs(abs(lon0) - 180.0) < 1e-9 and lat0 == 52.0


ALEUTIANS = [  # islands on both sides of ±180°, and one ring drawn across it unsplit
    shapely.box(172.0, 52.5, 174.0, 53.2),
    shapely.box(177.0, 51.5, 179.9, 52.2),
    shapely.box(-179.9, 51.5, -177.0, 52.3),
    shapely.Polygon([(179.0, 52.6), (-179.5, 52.6), (-179.5, 53.0), (179.0, 53.0)]),
    shapely.box(-168.0, 52.8, -165.0, 54.0),
]


def test_islands_across_the_antimeridian_extrude_compactly_with_auto(tmp_path: Path) -> None:
    """Auto centres Lambert azimuthal equal-area near 180°: the chain spans its ~1 900 km
    (geodesic), no island (the one drawn across ±180° unsplit too) spans more than a fifth of
    the map, and the islands keep their west-to-east order (planar degrees would not)."""
    path = write_geojson(tmp_path / "aleutians.geojson", ALEUTIANS, n=list(range(5)))
    auto = quiet([{"type": "extrude", "path": str(path)}])[0]
    width = GEOD.inv(172.0, 53.0, -165.0, 53.0)[2]
    assert extent(auto)[0] == pytest.approx(width, rel=0.05)
    assert extent(auto)[1] < 0.5 * width
    scene = auto_crs(to_lonlat(read_polygons(path).geometries, LONLAT))
    placed = project(np.array(ALEUTIANS), LONLAT, scene, "test")
    assert np.allclose(np.ptp(shapely.get_coordinates(placed), axis=0), extent(auto))
    for island in placed:  # the unsplit ring too: no polygon is smeared over the map
        assert np.ptp(shapely.get_coordinates(island), axis=0).max() < 0.2 * extent(auto)[0]
    west_to_east = [g.centroid.x for g in placed]  # 172°E lies west of 179.9°E, of -179.9°...
    assert west_to_east[0] < west_to_east[1] < west_to_east[2] < west_to_east[4]


def test_islands_across_the_antimeridian_render(tmp_path: Path, backend: str) -> None:
    path = write_geojson(tmp_path / "aleutians.geojson", ALEUTIANS, n=list(range(5)))
    layer = {"type": "extrude", "path": str(path), "height": 20000}
    result = render(validate(small_pipeline(layer)), backend=backend)
    assert result.image[..., :3].std() > 0.05


def test_world_scale_data_take_equal_earth_with_polygons_cut_at_its_seam() -> None:
    """Data reaching beyond 90° from their centre get Equal Earth on Greenwich; a polygon drawn
    across ±180° is cut there into two pieces (one at each edge of the map), each a twentieth of
    the map's width at most, together of the polygon's area on the ellipsoid (0.5 %: its sides
    are straight in the map); a ring around the South Pole (Antarctica-like, its pole edge from
    180° to -180°) is left whole along the bottom."""
    world = np.array([[-120.0, 40.0], [0.0, 50.0], [120.0, 30.0], [30.0, -30.0], [-150.0, 10.0]])
    crs = auto_crs(world)
    assert crs.coordinate_operation.method_name == "Equal Earth"
    straddle = shapely.Polygon([(175.0, 10.0), (-175.0, 10.0), (-175.0, 20.0), (175.0, 20.0)])
    band = shapely.segmentize(shapely.box(-179.0, -10.0, 179.0, 10.0), 1.0)
    pole = shapely.segmentize(
        shapely.Polygon([(-180, -70), (180, -70), (180, -90), (-180, -90)]), 1.0
    )
    cut, full, south = project(np.array([straddle, band, pole]), LONLAT, crs, "test")
    pieces = shapely.get_parts(cut)
    assert len(pieces) == 2
    width = np.ptp(shapely.get_coordinates(full)[:, 0])
    assert max(np.ptp(shapely.get_coordinates(p)[:, 0]) for p in pieces) < 0.05 * width
    along_parallels = shapely.segmentize(shapely.box(175.0, 10.0, 185.0, 20.0), 0.05)
    area = GEOD.geometry_area_perimeter(along_parallels)[0]
    assert sum(p.area for p in pieces) == pytest.approx(area, rel=5e-3)
    assert south.is_valid and south.area == pytest.approx(
        abs(GEOD.geometry_area_perimeter(pole)[0]), rel=5e-3
    )


@pytest.mark.parametrize("lons", [(10.0, 40.0), (170.0, -170.0)])
def test_lonlat_voronoi_points_are_cut_by_distances_on_the_ground(
    tmp_path: Path, lons: tuple[float, float]
) -> None:
    """lon/lat columns are projected: four corners (margin 0) make a map as wide as their
    geodesic distance (within 1 %), also across ±180°, instead of 30 or 340 planar degrees."""
    (tmp_path / "p.csv").write_text(
        "lon,lat,v\n" + "".join(f"{x},{y},1\n" for x in lons for y in (52.0, 52.5))
    )
    spec = {"type": "voronoi", "points": {"type": "csv", "path": "p.csv", "x": "lon", "y": "lat"},
            "margin": 0.0}  # fmt: skip
    tri = quiet([spec], tmp_path)[0]
    assert extent(tri)[0] == pytest.approx(GEOD.inv(lons[0], 52.25, lons[1], 52.25)[2], rel=0.01)
    planar = quiet([spec | {"projection": "none"}], tmp_path)[0]
    assert extent(planar)[0] == pytest.approx(abs(lons[1] - lons[0]))


def test_points_in_metres_keep_their_coordinates_under_auto(tmp_path: Path) -> None:
    """The default rule: x/y columns without a crs are world units, auto leaves them as they
    are (bit for bit what projection none gives), so existing Voronoi maps do not move."""
    (tmp_path / "p.csv").write_text("x,y\n0,0\n100,0\n0,80\n100,80\n50,40\n")
    spec = {"type": "voronoi", "points": {"type": "csv", "path": "p.csv"}}
    auto, none = (quiet([spec | {"projection": p}], tmp_path)[0] for p in ("auto", "none"))
    assert np.array_equal(auto.positions, none.positions)
    lonlat = {"type": "csv", "path": "p.csv", "crs": "EPSG:4326"}
    assert extent(quiet([spec | {"points": lonlat}], tmp_path)[0])[0] > 1e6


def test_layers_of_one_scene_share_one_projection(tmp_path: Path) -> None:
    """Two files built together are placed by one auto projection: their gap is the geodesic
    one; alone, each is centred on itself. Two different explicit CRSs are an error."""
    west = write_geojson(tmp_path / "w.geojson", [shapely.box(-74.0, 45.0, -73.9, 45.1)], n=[1])
    east = write_geojson(tmp_path / "e.geojson", [shapely.box(-71.1, 45.0, -71.0, 45.1)], n=[2])
    a, b = quiet([{"type": "extrude", "path": str(p)} for p in (west, east)])
    gap = b.positions[..., 0].min() - a.positions[..., 0].max()
    assert gap == pytest.approx(GEOD.inv(-73.9, 45.05, -71.1, 45.05)[2], rel=0.01)
    alone = quiet([{"type": "extrude", "path": str(west)}])[0]
    assert abs(alone.positions[..., 0].mean()) < 1e4 < abs(a.positions[..., 0].mean())
    clash = [{"type": "extrude", "path": str(west), "projection": "EPSG:32618"},
             {"type": "extrude", "path": str(east), "projection": "EPSG:3857"}]  # fmt: skip
    with pytest.raises(SceneError, match="share one projection"):
        build_layers(layers(clash))


def test_explicit_crs_matches_the_same_crs_given_as_a_proj_string(tmp_path: Path) -> None:
    """projection: EPSG:32618 (UTM 18N) puts a district where pyproj does; the PROJ string of
    the same CRS gives the same prisms."""
    path = write_geojson(tmp_path / "d.geojson", [SQUARE], n=[1])
    utm = quiet([{"type": "extrude", "path": str(path), "projection": "EPSG:32618"}])[0]
    proj = "+proj=utm +zone=18 +datum=WGS84 +units=m +no_defs"
    again = quiet([{"type": "extrude", "path": str(path), "projection": proj}])[0]
    assert np.allclose(utm.positions, again.positions, atol=1e-6)
    assert utm.positions[..., 0].min() == pytest.approx(
        project(np.array([SQUARE]), LONLAT, CRS.from_epsg(32618), "t")[0].bounds[0], abs=1e-6
    )


def test_distortion_beyond_the_bound_is_noted(tmp_path: Path) -> None:
    """Web Mercator over 20°..60° N scales areas by a factor of 3 or more: a note says so;
    auto (equal-area) over the same data says nothing."""
    path = write_geojson(tmp_path / "c.geojson", [shapely.box(-100.0, 20.0, -80.0, 60.0)], n=[1])
    _, notes = noted({"type": "extrude", "path": str(path), "projection": "EPSG:3857"})
    assert "scales areas by" in notes and "bound: 1%" in notes
    _, quiet_notes = noted({"type": "extrude", "path": str(path)})
    assert quiet_notes == ""


def test_voronoi_boundary_from_a_file_keeps_holes_and_islands(tmp_path: Path) -> None:
    """A boundary file (GeoJSON, lon/lat) with a hole and an island clips lon/lat cells: their
    total area is the boundary's geodesic area, within 0.5 %."""
    outline = shapely.MultiPolygon([HOLED, shapely.box(-73.15, 45.5, -73.05, 45.6)])
    write_geojson(tmp_path / "b.geojson", [outline], n=[1])
    (tmp_path / "p.csv").write_text("lon,lat\n-73.3,45.52\n-73.22,45.68\n-73.1,45.55\n")
    spec = {"type": "voronoi", "points": {"type": "csv", "path": "p.csv", "x": "lon", "y": "lat"},
            "boundary": {"path": "b.geojson"}, "height": 0}  # fmt: skip
    tri = quiet([spec], tmp_path)[0]
    tops = tri.positions[np.isclose(tri.positions[..., 2], 0).all(axis=1)]
    areas = np.abs(np.cross(tops[:, 1] - tops[:, 0], tops[:, 2] - tops[:, 0])[:, 2]) / 2
    geodesic = abs(GEOD.geometry_area_perimeter(outline)[0])
    assert areas.sum() / 2 == pytest.approx(geodesic, rel=0.005)  # top and bottom faces


# --- errors ------------------------------------------------------------------------------------


def one_line_error(spec: dict, base: Path) -> str:
    """The one line that the error of validating and building the layer adds to its heading
    (a pipeline error is '<source>: invalid pipeline' and a line per problem)."""
    with pytest.raises((PipelineError, SceneError)) as info:
        validated = validate(small_pipeline(spec), base_dir=base)
        build_layers(validated.scene.layers)
    lines = str(info.value).strip().splitlines()
    assert len(lines) == (2 if isinstance(info.value, PipelineError) else 1), lines
    return lines[-1]


def test_errors_are_one_clear_line(tmp_path: Path) -> None:
    """A missing file, a CRS pyproj rejects, a table without geometry: one line each."""
    (tmp_path / "table.csv").write_text("a,b\n1,2\n")
    write_geojson(tmp_path / "d.geojson", [SQUARE], n=[1])
    assert "missing.gpkg" in one_line_error({"type": "extrude", "path": "missing.gpkg"}, tmp_path)
    bad_crs = one_line_error(
        {"type": "extrude", "path": "d.geojson", "projection": "EPSG:0"}, tmp_path
    )
    assert "pyproj does not accept the CRS 'EPSG:0'" in bad_crs
    table = one_line_error({"type": "extrude", "path": "table.csv"}, tmp_path)
    assert "has no geometry column (its fields: a, b)" in table


def test_ring_winding_around_a_pole_across_the_seam_is_noted_and_kept() -> None:
    """A ring round the North Pole at 80° N (not closed along the pole) cannot be cut at the
    seam: it is projected as given and a note says so."""
    crs = auto_crs(np.array([[-120.0, 40.0], [0.0, 50.0], [120.0, 30.0], [30.0, -30.0]]))
    ring = shapely.Polygon([(0.0, 80.0), (120.0, 80.0), (-120.0, 80.0)])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DataWarning)
        (kept,) = project(np.array([ring]), LONLAT, crs, "arctic")
    assert "arctic: 1 polygons wind around a pole across 180°" in str(caught[0].message)
    assert len(shapely.get_coordinates(kept)) == len(shapely.get_coordinates(ring))


def test_voronoi_points_from_parquet_match_the_csv(tmp_path: Path) -> None:
    """Points read from Parquet (numbers stay numbers) give the CSV's cells."""
    table = pandas.DataFrame({"lon": [10.0, 12.0, 11.0], "lat": [50.0, 50.5, 51.0], "v": [1, 2, 3]})
    table.to_csv(tmp_path / "p.csv", index=False)
    table.to_parquet(tmp_path / "p.parquet")
    cells = [
        quiet([{"type": "voronoi", "height": {"field": "v"},
                "points": {"type": "csv", "path": f"p.{s}", "x": "lon", "y": "lat"}}], tmp_path)[0]
        for s in ("csv", "parquet")
    ]  # fmt: skip
    assert np.array_equal(cells[0].positions, cells[1].positions)
    assert extent(cells[0])[0] > 1e5  # lon/lat by the column names: metres
