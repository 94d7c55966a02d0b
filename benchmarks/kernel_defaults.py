"""Which kernel should anti-aliasing and depth of field use by default: FLIP against ray tracing.

``python -m benchmarks.kernel_defaults --size 1280x720 --frames 16,64,256 --seeds 3`` prints a
markdown table: for each kernel (the current Poisson, PMJ02, Halton, R2 / golden angle, and a
best-candidate blue-noise set made here), each frame count and each effect alone on the default
city (AA: the pixel box; DoF: the thin lens), the mean FLIP of the multi-frame against the
ray-traced reference (the mean of two traces with independent seeds), averaged over kernel
seeds, with their spread. The last row is the reference's own noise floor: FLIP between its
two traces. References are cached under $MFPIPE_CACHE, by default a folder of the system's
temporary directory, so a rerun only renders the multi-frames.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path
from unittest import mock

import numpy as np

from mfpipe import load, metrics, references
from mfpipe.default import default_pipeline
from mfpipe.effects import antialiasing, depth_of_field
from mfpipe.scheduler import Renderer
from mfpipe_kernels import centred_disc, centred_square, concentric_disc, order_points

BEST_CANDIDATE = "best_candidate"
KINDS = ("poisson", "pmj02", "halton", "golden_angle", BEST_CANDIDATE)
"""The compared kernels: the library's kinds, and Mitchell's best-candidate blue noise."""
EFFECTS = {"AA": "antialiasing", "DoF": "depth_of_field"}
CANDIDATES_PER_POINT = 10
"""Mitchell's best-candidate: point i is the farthest of 10 * i + 1 uniform candidates."""


def best_candidate(n: int, seed: int) -> np.ndarray:
    """n points of [-0.5, 0.5)^2 by Mitchell's best-candidate algorithm on the unit torus (a
    progressive blue-noise set: every prefix is evenly spread)."""
    rng = np.random.default_rng([seed, 7])
    points = [rng.random(2)]
    for i in range(1, n):
        candidates = rng.random((CANDIDATES_PER_POINT * i + 1, 2))
        delta = np.abs(candidates[:, None, :] - np.array(points)[None, :, :])
        delta = np.minimum(delta, 1.0 - delta)
        nearest = np.einsum("ijk,ijk->ij", delta, delta).min(axis=1)
        points.append(candidates[int(np.argmax(nearest))])
    return np.array(points) - 0.5


def _square(kind: str, n: int, seed: int, order: str, stream: int) -> np.ndarray:
    """square_kernel's signature, returning the centred best-candidate set."""
    return order_points(centred_square(best_candidate(n, seed)), order, seed, stream)


def _disc(kind: str, n: int, seed: int, order: str, stream: int) -> np.ndarray:
    """disc_kernel's signature: the best-candidate square under the concentric map, centred."""
    disc = centred_disc(concentric_disc(centred_square(best_candidate(n, seed))))
    return order_points(disc, order, seed, stream)


@contextlib.contextmanager
def kernels_of(kind: str) -> Iterator[str]:
    """The kernel type to write in the pipeline; for best-candidate, the effects' kernel
    functions replaced by it while the context is open (the schema does not name it)."""
    if kind != BEST_CANDIDATE:
        yield kind
        return
    with (
        mock.patch.object(antialiasing, "square_kernel", _square),
        mock.patch.object(depth_of_field, "disc_kernel", _disc),
    ):
        yield "uniform"


def stack(size: tuple[int, int], effect: str) -> dict:
    """The default city at size with one effect of the default pipeline, rgba32f."""
    data = default_pipeline().model_dump()
    data["output"]["size"] = list(size)
    data["effects"] = [e for e in data["effects"] if e["type"] == effect]
    data["accumulation"] = {"format": "rgba32f", "rounding": "nearest", "seed": 0}
    return data


def render(data: dict, backend: str, kind: str, n: int, seed: int) -> np.ndarray:
    """The multi-frame of n frames with the effect's kernel set to kind and seed."""
    with kernels_of(kind) as written, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kernel = {"type": written, "seed": seed, "order": "shuffled"}
        effects = [{**e, "kernel": kernel} for e in data["effects"]]
        with Renderer({**data, "frames": n, "effects": effects}, backend) as r:
            r.run()
            return r.image()


def measure(data: dict, args: argparse.Namespace) -> dict[str, list[tuple[float, float]]]:
    """Per kind, (mean, spread over seeds) of FLIP against the reference at each frame count;
    under 'floor', FLIP between the reference's two traces."""
    pair = references.independent_pair(load(data), args.backend)
    assert pair is not None, "the effect has a ray-traced reference"
    a = (pair.image + pair.noise).astype(np.float32)
    b = (pair.image - pair.noise).astype(np.float32)
    rows = {"floor": [(metrics.flip(a, b), 0.0)] * len(args.frames)}
    for kind in KINDS:
        rows[kind] = []
        for n in args.frames:
            flips = [
                metrics.flip(pair.image, render(data, args.backend, kind, n, seed))
                for seed in range(args.seeds)
            ]
            rows[kind].append((float(np.mean(flips)), float(np.std(flips))))
    return rows


def table(results: dict[str, dict[str, list[tuple[float, float]]]], frames: list[int]) -> str:
    """The markdown table: one row per kernel, one column per effect and frame count."""
    heads = [f"{effect} n={n}" for effect in results for n in frames]
    lines = ["| kernel | " + " | ".join(heads) + " |", "|---" * (len(heads) + 1) + "|"]
    for kind in (*KINDS, "floor"):
        cells = [
            f"{mean:.5f}" + (f" ± {spread:.5f}" if kind != "floor" else "")
            for rows in results.values()
            for mean, spread in rows[kind]
        ]
        label = "reference floor (two seeds)" if kind == "floor" else kind
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    """Measure every kernel on both effects and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1280x720", help="WxH")
    parser.add_argument("--frames", default="16,64,256", help="frame counts, comma-separated")
    parser.add_argument("--seeds", type=int, default=3, help="kernel seeds averaged per cell")
    parser.add_argument("--backend", default="warp", help="the backends are bit-identical")
    args = parser.parse_args()
    args.frames = [int(v) for v in args.frames.split(",")]
    width, height = (int(v) for v in args.size.split("x"))
    os.environ.setdefault("MFPIPE_CACHE", str(Path(tempfile.gettempdir()) / "mfpipe-kernels"))
    results = {
        label: measure(stack((width, height), effect), args) for label, effect in EFFECTS.items()
    }
    print(f"mean FLIP at {width}x{height}, {args.backend}, mean ± spread over {args.seeds} seeds")
    print(table(results, args.frames))


if __name__ == "__main__":
    main()
