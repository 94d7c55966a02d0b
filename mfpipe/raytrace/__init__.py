"""An independent ray-traced reference: what the progressive effects converge to, by rays.

It shares only inputs with the rasterizers (the prepared scene, the camera framing, the effects'
parameters; modules: setup, samples, kernels, trace) and evaluates each effect's limit by
Monte Carlo integration over one warp BVH (``wp.Mesh``, cpu device):

* anti-aliasing: rays over the pixel box (box filter: the exact pixel-area coverage);
* depth of field: the thin lens, uniform over a lens disc of radius coc * focal distance,
  focused on the plane at the focal distance (view depth);
* soft shadows: the visibility of the light's disc (directions axis + tan(angular radius) *
  a point uniform on the unit disc, as the soft-shadows rule jitters the light); a light of
  radius 0 gives the hard shadow;
* SSAO: ambient occlusion of its radius,
  ``ao = clamp(1 - intensity * (1/pi) * integral over the hemisphere of V_r(w) cos(w, n) dw, 0,
  1)``, V_r(w) = 1 where the ray from P along w meets a surface within the radius r more than
  bias above P's tangent plane: the cosine-weighted share of blocked directions, estimated
  with cosine-distributed rays. SSAO estimates the same integral with the same weighting
  (cosine-distributed directions marched against the depth buffer, see
  mfpipe.conventions.ssao_reference); it falls short where the depth buffer hides what blocks
  P (geometry behind the visible layer or off screen), which this reference shows.
  mfpipe.raytrace.ambient_occlusion is the same model on an ambient-only white scene: the
  image is ao itself.

* a distance blend (depth cueing): each hit's colour blended towards a colour by a factor of
  its distance from the eye, the factor tabulated from the effect rule's formula.

Shading is mfpipe.conventions' formula, rgb = albedo (ambient ao + intensity E), with E the
light's mean of max(n.l, 0) times visibility. Clip planes are not modelled (auto ones are
fitted to clip nothing).
"""

from __future__ import annotations

from mfpipe.raytrace.settings import DEFAULT, Result, Settings
from mfpipe.raytrace.setup import DistanceBlend, Model, model, modelled, unmodelled
from mfpipe_schemas import Pipeline


def render(pipeline: Pipeline | dict | str, settings: Settings = DEFAULT) -> Result:
    """Ray-trace a pipeline with every effect it enables (mfpipe.raytrace.trace.render); warp
    is imported on the first call, not with this package."""
    from mfpipe.raytrace import trace

    return trace.render(pipeline, settings)


__all__ = [
    "DEFAULT",
    "DistanceBlend",
    "Model",
    "Result",
    "Settings",
    "model",
    "modelled",
    "render",
    "unmodelled",
]
