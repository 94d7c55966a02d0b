"""The moderngl backend: the plan's passes in GLSL on a headless EGL context."""

from .backend import ModernGLBackend

__all__ = ["ModernGLBackend"]
