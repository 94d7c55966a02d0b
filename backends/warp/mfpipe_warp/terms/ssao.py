"""SSAO's shading term as a warp function: the ambient factor ao, read at the shaded pixel from
the ssao pass's buffer (mfpipe.conventions.ssao_reference computes it; the GLSL twin is
mfpipe_moderngl/terms/ssao.py)."""

from __future__ import annotations

from typing import Any

import warp as wp

from mfpipe_warp.terms import Surface

wp.set_module_options({"enable_backward": False})


@wp.struct
class Inputs:
    """The occlusion of every pixel (window rows)."""

    ao: wp.array(dtype=float)


@wp.func
def term(terms: Any, surface: Surface) -> float:
    """ao at the shaded pixel."""
    return terms.ssao.ao[surface.index]
