"""Converged SSAO against ray-traced ambient occlusion of the same radius, on the default city.

``python -m benchmarks.ssao_calibration --size 480x270 --frames 256`` prints, for the SSAO of
the default pipeline (auto radius, intensity 1, 8 directions a frame) on the default city with
ambient light only: the mean LDR-FLIP of the converged ao (the mean of the frames' ao buffers,
as grey images) against mfpipe.raytrace.ambient_occlusion of the same radius, the mean ao
difference (SSAO minus ray-traced, all surfaces, walls, and roofs and ground), and their
correlation. Screen space sees only the nearest surface of each pixel inside the frame: what
it hides (the back of a building, the street behind it) counts as solid for the radius behind
the visible surface, and what lies off screen never occludes.
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

from mfpipe import load, metrics
from mfpipe.default import default_pipeline
from mfpipe.effects.ssao import radius_and_bias
from mfpipe.raytrace.ambient_occlusion import ambient_occlusion
from mfpipe.scheduler import Renderer
from mfpipe_schemas import Pipeline

WALL = 0.5
"""|n.z| under this is a wall."""


def ambient_city(size: tuple[int, int], ssao: dict, frames: int) -> Pipeline:
    """The default city lit by ambient light only, with one SSAO entry."""
    data = default_pipeline().model_dump()
    data["output"]["size"] = list(size)
    data["scene"]["light"].update(intensity=0.0, ambient=1.0)
    data["effects"] = [{"type": "ssao", **ssao}]
    data["frames"] = frames
    return load(data)


def converged_ao(pipeline: Pipeline, backend: str) -> tuple[np.ndarray, np.ndarray, float]:
    """The mean of every frame's ao buffer, the pixels' normals (top row first) and the
    radius the rule resolved."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with Renderer(pipeline.model_dump(), backend) as r:
            total = np.zeros(tuple(reversed(pipeline.output.size)))
            for _ in range(r.frames):
                r.step(1)
                total += r.image("ao")
            radius, _ = radius_and_bias(pipeline.effect("ssao"), r.scene)
            return total / r.frames, r.image("normal"), radius


def grey(ao: np.ndarray) -> np.ndarray:
    """ao as an RGBA image (linear grey, alpha 1)."""
    return np.dstack([ao, ao, ao, np.ones_like(ao)]).astype(np.float32)


def main() -> None:
    """Print one line per SSAO setting and backend."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="480x270", help="WxH")
    parser.add_argument("--frames", type=int, default=256)
    parser.add_argument("--backends", default="warp")
    parser.add_argument("--ao-samples", type=int, default=1024, help="ray-traced rays a pixel")
    args = parser.parse_args()
    size = tuple(int(v) for v in args.size.split("x"))
    entry = next(e for e in default_pipeline().effects if e.type == "ssao")
    settings = {"default pipeline": {"intensity": entry.intensity, "samples_per_frame": 8}}
    for name, ssao in settings.items():
        pipeline = ambient_city(size, ssao, args.frames)
        for backend in args.backends.split(","):
            ao, normal, radius = converged_ao(pipeline, backend)
            truth = ambient_occlusion(pipeline, radius, ao_samples=args.ao_samples)
            covered = np.linalg.norm(normal, axis=-1) > 0.5
            walls = covered & (np.abs(normal[..., 2]) < WALL)
            diff = ao - truth
            print(
                f"{name} ({ssao or 'as the schema'}), {backend}, radius {radius:.3g}: FLIP "
                f"{metrics.flip(grey(truth), grey(ao)):.4f}, mean dY {diff[covered].mean():+.4f} "
                f"(walls {diff[walls].mean():+.4f}, roofs and ground "
                f"{diff[covered & ~walls].mean():+.4f}), correlation "
                f"{np.corrcoef(ao[covered], truth[covered])[0, 1]:.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
