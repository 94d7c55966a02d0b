"""Longitude/latitude -> metres: a spherical transverse Mercator around the data's centre."""

from __future__ import annotations

import numpy as np

EARTH_RADIUS = 6_371_008.8
"""Mean Earth radius (IUGG), metres."""


def transverse_mercator(lonlat: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(N, 2) degrees -> (N, 2) metres east/north of centre (lon0, lat0), on a sphere.

    Conformal; the scale is exact on the central meridian and grows as 1/cos of the angular
    distance from it (+0.1 % at 280 km), so a city or a region keeps its shapes and areas.
    """
    lam = np.radians(lonlat[:, 0] - centre[0])
    phi = np.radians(lonlat[:, 1])
    b = np.cos(phi) * np.sin(lam)
    x = EARTH_RADIUS * np.arctanh(b)
    y = EARTH_RADIUS * (np.arctan2(np.tan(phi), np.cos(lam)) - np.radians(centre[1]))
    return np.column_stack([x, y])
