"""What a rule for one effect holds, and the planning context it is given.

A rule is everything mfpipe knows about one effect type: its schema, the per-frame inputs it
varies (and when), the sample streams it declares and the samples themselves, the passes it
adds, what a change of it re-runs, the typed per-pass uniforms it puts into the Plan, the
options the accuracy study sweeps, its independent reference, what it changes in the ray
tracer's model and the viewer's sliders for it. The planner (mfpipe.plan), the change -> pass
map (plan.CHANGES, read by scheduler.Renderer.invalidate), the references, the ray tracer
(mfpipe.raytrace.setup), the viewer's controls and the accuracy study read rules; nothing else
names an effect.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import BaseModel

from mfpipe.contract import (
    CameraSetup,
    FrameSamples,
    Pass,
    PreparedScene,
    Stream,
    Term,
    Uniform,
)
from mfpipe_kernels import KINDS
from mfpipe_schemas import Pipeline


@dataclass(frozen=True)
class Context:
    """What a rule may read while planning: the pipeline, the scene, n and what varies."""

    pipeline: Pipeline
    scene: PreparedScene
    frames: int
    """The planned n (1 when nothing varies)."""
    varying: frozenset[str]
    """The inputs that vary per frame in this plan (empty when n = 1)."""
    camera: CameraSetup | None = None
    """The resolved camera (make_plan gives it; rules read it for on-screen sizes)."""

    @property
    def scene_radius(self) -> float:
        """Half the diagonal of everything drawn (the light's map is fitted to this sphere)."""
        bounds = self.scene.bounds
        return max(0.5 * float(np.linalg.norm(bounds[1] - bounds[0])), 1e-6)

    def view_depths(self) -> tuple[float, float]:
        """The nearest and farthest view depth of the scene's bounding box, within the clip
        planes: the range on-screen sizes are taken over (needs camera)."""
        if self.camera is None:
            raise ValueError("view_depths needs the Context's camera")
        lo, hi = self.scene.bounds
        corners = np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])],
            np.float64,
        )
        depth = -(corners @ self.camera.view[2, :3] + self.camera.view[2, 3])
        near, far = self.camera.near, self.camera.far
        return float(np.clip(depth.min(), near, far)), float(np.clip(depth.max(), near, far))


@dataclass(frozen=True)
class Contribution:
    """What a rule puts into the Plan besides samples and passes: typed uniforms, shading
    terms, notes."""

    passes: dict[str, dict[str, Uniform]] = field(default_factory=dict)
    """Typed uniforms of passes, by pass name (Plan.uniforms; a name the core already gives
    that pass is replaced): a new effect needs no new Plan field."""
    terms: tuple[Term, ...] = ()
    """Its shading terms (Plan.terms), with their own uniforms."""
    notes: tuple[str, ...] = ()
    auto: dict[str, float] = field(default_factory=dict)
    """The values it resolved from `auto` (name -> world units), listed by `mfpipe plan`."""


@dataclass(frozen=True)
class Sweep:
    """An option of an effect that trades accuracy for time (swept by `mfpipe accuracy`).

    Effects sharing a sweep name are swept together (the kernel of every jittered effect).
    """

    name: str
    options: tuple
    path: tuple[str, ...]
    """The effect's field to set, e.g. ("kernel", "type")."""
    label: str = "{}"
    """How an option is written in the report."""
    moves_limit: bool | Callable[[dict], bool] = False
    """True when the option changes what the multi-frame converges to (the shadow map size),
    or a test of the effect's data that says when it does (SSAO samples): the reference is then
    the most accurate (largest) option, not the stack."""
    relative: bool = False
    """True when the options are shares of the value as written (a resolution, such as the
    shadow map's, that a study at a reduced size scales with the image): the values swept are
    values(written)."""

    def moves(self, effect: dict) -> bool:
        """Whether the option moves the limit of this effect (as data)."""
        return self.moves_limit(effect) if callable(self.moves_limit) else self.moves_limit

    def apply(self, effect: dict, option: object) -> dict:
        """The effect (as data) with this option set."""
        return _set(effect, self.path, option)

    def values(self, written: object, least: int = 1) -> tuple:
        """The option values swept around the value as written (the options themselves unless
        relative; relative ones rounded up, as image_scaled rounds, and at least `least`)."""
        if not self.relative or not isinstance(written, int | float):
            return self.options
        return tuple(dict.fromkeys(max(least, math.ceil(written * s)) for s in self.options))


def _set(data: dict, path: tuple[str, ...], value: object) -> dict:
    head, *rest = path
    return {**data, head: _set(data[head], tuple(rest), value) if rest else value}


@dataclass(frozen=True)
class Control:
    """A slider of the viewer's page: the effect's field (or the scene's light's, `light`)
    it sets, its range around the file's own value, and the unit its label shows."""

    name: str
    unit: str
    """What the value is counted in, shown next to the slider ('' for a plain ratio)."""
    low: float
    high: float
    step: float
    scale: Literal["absolute", "relative"] = "absolute"
    """absolute: low, high and step as they are, high raised to stretch times the file's value;
    relative: each a share of the file's value (a world-unit radius of any scene's scale)."""
    stretch: float = 0.0
    light: bool = False
    """True when the slider sets the scene's light rather than a field of the effect."""

    def range(self, start: float) -> tuple[float, float, float]:
        """(min, max, step) of the slider for the file's value start."""
        if self.scale == "relative":
            return start * self.low, start * self.high, start * self.step
        return self.low, max(self.high, self.stretch * start), self.step


LEAST_VISIBLE_BLUR = 0.1
"""Pixels: a blur (lens or penumbra) narrower than this everywhere is noted as below the output."""

KERNEL_SWEEP = Sweep("kernel", KINDS, ("kernel", "type"))
"""Every jittered effect's kernel type (the kernel vocabulary of mfpipe_schemas.kernel)."""


class EffectRule:
    """One effect type's rule. Subclasses set the class attributes and override what differs."""

    schema: ClassVar[type[BaseModel]]
    """The pydantic model of the effect (its `type` literal names the rule)."""
    inputs: ClassVar[tuple[str, ...]] = ()
    """The per-frame inputs of passes it can vary (clip_offset, lens_offset, light, ssao)."""
    still_note: ClassVar[str | None] = None
    """The plan's note when the effect is enabled but varies nothing."""
    passes_before: ClassVar[tuple[Pass, ...]] = ()
    """Passes it adds before the geometry pass (they read no G-buffer, e.g. a shadow map)."""
    passes_after: ClassVar[tuple[Pass, ...]] = ()
    """Passes it adds after the geometry pass (screen-space passes reading the G-buffer)."""
    reruns: ClassVar[tuple[str, ...]] = ()
    """Passes a change of its settings re-runs (and with them every pass that reads them)."""
    sweeps: ClassVar[tuple[Sweep, ...]] = ()
    """Options the accuracy study sweeps for it."""
    reference: ClassVar[str | None] = None
    """Name of its independent reference in mfpipe.references (for the effect alone)."""
    controls: ClassVar[tuple[Control, ...]] = ()
    """Its sliders on the viewer's page, in the order shown (none: a toggle only)."""
    traced_truth: ClassVar[Literal["convergence", "bias"]] = "convergence"
    """What its ray-traced model is to the estimator: its own limit (convergence), or a model
    of the same quantity that the estimator only approximates (bias: the study's rows of a stack
    with it are bias rows)."""

    @property
    def type(self) -> str:
        """The schema's effect type string."""
        return self.schema.model_fields["type"].default

    def image_sized(self) -> tuple[str, ...]:
        """The effect's fields that size one of its passes (Pass.sized_by, e.g. the shadow
        map's map_size): resolutions that go with the image's."""
        passes = (*self.passes_before, *self.passes_after)
        return tuple(p.sized_by.split(".", 1)[1] for p in passes if p.sized_by)

    def varying(self, effect: Any, pipeline: Pipeline) -> frozenset[str]:
        """The inputs this enabled effect varies per frame (all of its inputs by default)."""
        return frozenset(self.inputs)

    def streams(self, effect: Any, ctx: Context) -> tuple[Stream, ...]:
        """The sample streams it adds to the core's (name, still value of one frame)."""
        return ()

    def samples(self, effect: Any, ctx: Context, samples: FrameSamples) -> dict[str, np.ndarray]:
        """Streams (float64, n first, a declared stream's shape) that replace those planned so
        far (each stream's still value, then each earlier rule's)."""
        return {}

    def configure(self, step: Pass, effect: Any, ctx: Context) -> Pass:
        """One of its passes as this plan holds it (e.g. with its target's size)."""
        return step

    def contribute(self, effect: Any, ctx: Context, samples: FrameSamples) -> Contribution:
        """The typed per-pass uniforms, shading terms, notes and resolved auto values it
        contributes."""
        return Contribution()

    def no_op(self, effect: Any, pipeline: Pipeline) -> str | None:
        """Why this enabled effect cannot change any pixel (the planner then plans nothing for
        it and notes the reason), or None when it can. Only exact no-ops: the image with the
        effect pruned must equal the image with it simulated."""
        return None

    def traced(self, effect: Any, ctx: Context) -> dict[str, Any]:
        """What it changes in the ray tracer's model (mfpipe.raytrace.setup.Model: field ->
        value; ctx has the camera). A rule whose effect the ray tracer has no model of leaves
        this out (mfpipe.raytrace.setup.modelled)."""
        raise NotImplementedError(f"the ray tracer has no model of {self.type}")

    def below_output(self, effect: Any, ctx: Context) -> str | None:
        """A note when the effect is simulated but its largest change is under what the output
        can show (e.g. a blur under a tenth of a pixel), or None."""
        return None
