"""The warp backend: a software rasterizer written as warp kernels (CPU, or CUDA when present)."""

from mfpipe.backends.warp.backend import WarpBackend

__all__ = ["WarpBackend"]
