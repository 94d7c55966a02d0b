"""Write apartments.csv: a seeded, synthetic but realistic set of 400 apartment listings.

Positions (metres, local grid) cluster around three neighbourhood centres; living space
(square metres) is log-normal; the price (euros) grows with living space and falls with the
distance to the centre of town. Eight prices are left empty, as listings "on request", so the
example also shows how missing values are drawn. Run: python make_apartments.py
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

COUNT = 400
CENTRES = np.array([[1500.0, 1000.0], [700.0, 1500.0], [2400.0, 600.0]])
SPREAD = np.array([450.0, 300.0, 350.0])
SHARE = np.array([0.5, 0.25, 0.25])


def main(path: Path = Path(__file__).parent / "apartments.csv") -> None:
    """Generate the listings and write them to path (default: apartments.csv beside this)."""
    rng = np.random.default_rng(2017)
    group = rng.choice(len(CENTRES), size=COUNT, p=SHARE)
    xy = CENTRES[group] + rng.normal(size=(COUNT, 2)) * SPREAD[group, None]
    size = np.array([3000.0, 2000.0])
    xy = np.abs(xy)  # reflect into the town's extent: no two listings at one spot
    xy = np.where(xy > size, 2.0 * size - xy, xy).round(1)
    assert len(np.unique(xy, axis=0)) == COUNT, "two listings share a position"
    space = np.clip(rng.lognormal(np.log(72.0), 0.35, COUNT), 18.0, 260.0).round()
    distance = np.linalg.norm(xy - CENTRES[0], axis=1)
    per_m2 = 5200.0 * np.exp(-distance / 1800.0) * rng.lognormal(0.0, 0.12, COUNT) + 1800.0
    price = (space * per_m2 / 1000.0).round() * 1000.0
    rooms = np.clip(np.round(space / 28.0 + rng.normal(0.0, 0.5, COUNT)), 1, 7).astype(int)
    on_request = rng.choice(COUNT, size=8, replace=False)
    with path.open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["id", "x", "y", "living_space", "rooms", "price"])
        for k in range(COUNT):
            shown = "" if k in on_request else f"{price[k]:.0f}"
            out.writerow(
                [k + 1, f"{xy[k, 0]:.1f}", f"{xy[k, 1]:.1f}", f"{space[k]:.0f}", rooms[k], shown]
            )


if __name__ == "__main__":
    main()
