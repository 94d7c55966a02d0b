"""Polygons (with holes) -> prisms: earcut-triangulated top and bottom, a quad per ring edge."""

from __future__ import annotations

import mapbox_earcut
import numpy as np
import shapely

from mfpipe.sources.triangles import Triangles


def _caps(parts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Counter-clockwise triangles (T, 3, 2) of the polygons' areas and each one's part index.

    Only x and y are read: a z of 3D coordinates (GeoJSON elevations) is dropped."""
    triangles, owners = [], []
    for k, polygon in enumerate(parts):
        rings = [polygon.exterior, *polygon.interiors]
        coords = [np.asarray(ring.coords)[:-1, :2] for ring in rings]  # drop the closing vertex
        if len(coords[0]) < 3:
            continue  # an empty exterior encloses nothing
        coords = [c for c in coords if len(c) >= 3]  # an empty hole cuts nothing out
        xy = np.concatenate(coords)
        ends = np.cumsum([len(c) for c in coords]).astype(np.uint32)
        # Triangulate relative to one vertex: earcut's arithmetic then sees small numbers.
        index = mapbox_earcut.triangulate_float64(xy - xy[0], ends).astype(np.int64)
        triangles.append(xy[index.reshape(-1, 3)])
        owners.append(np.full(len(index) // 3, k))
    if not triangles:
        return np.empty((0, 3, 2)), np.empty(0, np.int64)
    tri = np.concatenate(triangles)
    edge1, edge2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    clockwise = edge1[:, 0] * edge2[:, 1] - edge1[:, 1] * edge2[:, 0] < 0.0
    tri[clockwise] = tri[clockwise][:, ::-1]
    return tri, np.concatenate(owners)


def _sides(parts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ring edges as start (E, 2) and end (E, 2) points with each one's part index.

    With exteriors counter-clockwise and holes clockwise, the solid is left of every edge.
    """
    rings, ring_part = shapely.get_rings(parts, return_index=True)
    coords, ring = shapely.get_coordinates(rings, return_index=True)
    same_ring = ring[:-1] == ring[1:]
    return coords[:-1][same_ring], coords[1:][same_ring], ring_part[ring[:-1][same_ring]]


def prism_triangles(
    geometries: np.ndarray, base: np.ndarray, height: np.ndarray, colors: np.ndarray
) -> Triangles:
    """Prisms of (multi)polygons (G,) from base (G,) up by height (G,), colours (G, 3) linear.

    Empty geometries give nothing; faces of zero area (e.g. sides of zero height) are dropped.
    """
    parts, owner = shapely.get_parts(geometries, return_index=True)
    keep = shapely.area(parts) > 0.0
    parts, owner = shapely.orient_polygons(parts[keep], exterior_cw=False), owner[keep]
    tri, tri_part = _caps(parts)
    start, end, edge_part = _sides(parts)
    low, high = base[owner], base[owner] + height[owner]

    def lift(xy: np.ndarray, z: np.ndarray) -> np.ndarray:
        return np.concatenate([xy, np.broadcast_to(z[..., None], (*xy.shape[:-1], 1))], axis=-1)

    top = lift(tri, np.repeat(high[tri_part][:, None], 3, axis=1))
    bottom = lift(tri[:, ::-1], np.repeat(low[tri_part][:, None], 3, axis=1))
    z0, z1 = low[edge_part], high[edge_part]
    a0, b0, a1, b1 = lift(start, z0), lift(end, z0), lift(start, z1), lift(end, z1)
    sides = np.concatenate([np.stack([a0, b0, b1], 1), np.stack([a0, b1, a1], 1)])
    positions = np.concatenate([top, bottom, sides])
    part = np.concatenate([tri_part, tri_part, edge_part, edge_part])
    face_colors = colors[owner[part]] if len(part) else np.empty((0, 3))
    cross = np.cross(positions[:, 1] - positions[:, 0], positions[:, 2] - positions[:, 0])
    nonzero = np.linalg.norm(cross, axis=1) > 0.0
    drawn = len(np.unique(owner)) if len(owner) else 0
    return Triangles(positions[nonzero], face_colors[nonzero], drawn)
