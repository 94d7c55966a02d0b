"""The warp backend: a software rasterizer written as warp kernels (CPU, or CUDA when present)."""

from .backend import WarpBackend

__all__ = ["WarpBackend"]
