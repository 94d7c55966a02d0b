"""The moderngl backend: the plan's passes in GLSL 330 on a headless EGL context."""

from .backend import ModernGLBackend

__all__ = ["ModernGLBackend"]
