"""The camera the page moves: a target, a distance and two angles, written as eye and target."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

ORBIT_DEGREES = 0.4
"""Degrees of azimuth or elevation per pixel of mouse drag."""

PAN_SHARE = 0.0015
"""Target movement per pixel of drag, as a share of the eye's distance to it."""

ELEVATION_RANGE = (2.0, 88.0)
"""Degrees above the ground the orbit keeps to (straight down, up = z would be degenerate)."""


@dataclass(frozen=True)
class Orbit:
    """An orbit camera in world units and degrees; azimuth from +x around z, as mfpipe's."""

    target: tuple[float, float, float]
    distance: float
    azimuth: float
    elevation: float

    @classmethod
    def looking(cls, eye: np.ndarray, target: np.ndarray) -> Orbit:
        """The orbit whose eye and target are the given world points."""
        offset = np.asarray(eye, np.float64) - np.asarray(target, np.float64)
        distance = float(np.linalg.norm(offset))
        azimuth = math.degrees(math.atan2(offset[1], offset[0]))
        elevation = math.degrees(math.asin(float(offset[2]) / distance))
        return cls(tuple(float(v) for v in target), distance, azimuth, elevation)  # type: ignore[arg-type]

    def eye(self) -> np.ndarray:
        """The eye's world position."""
        az, el = math.radians(self.azimuth), math.radians(self.elevation)
        direction = np.array(
            [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]
        )
        return np.asarray(self.target) + self.distance * direction

    def orbited(self, dx: float, dy: float) -> Orbit:
        """Dragged by (dx, dy) pixels: around the target, elevation kept in ELEVATION_RANGE."""
        low, high = ELEVATION_RANGE
        elevation = min(max(self.elevation + dy * ORBIT_DEGREES, low), high)
        return replace(self, azimuth=self.azimuth - dx * ORBIT_DEGREES, elevation=elevation)

    def panned(self, dx: float, dy: float) -> Orbit:
        """Dragged by (dx, dy) pixels: eye and target move together in the view plane."""
        forward = np.asarray(self.target) - self.eye()
        right = np.cross(forward, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        up /= np.linalg.norm(up)
        step = self.distance * PAN_SHARE
        target = np.asarray(self.target) + step * (-dx * right + dy * up)
        return replace(self, target=tuple(float(v) for v in target))

    def zoomed(self, factor: float) -> Orbit:
        """The distance times factor (> 1: out, < 1: in)."""
        if not (math.isfinite(factor) and factor > 0):
            raise ValueError(f"zoom factor must be a positive number, not {factor!r}")
        return replace(self, distance=self.distance * factor)

    def camera(self) -> dict[str, list[float]]:
        """The pipeline camera fields that place it: eye and target."""
        return {"eye": [float(v) for v in self.eye()], "target": list(self.target)}
