"""The contract between the planner and the backends: what a backend is given.

Pure data, numpy only (no GL, no warp, no pydantic): the prepared scene, the camera, the passes
of a plan, the per-frame samples and the plan itself. A backend reads these and nothing else of
mfpipe's (besides mfpipe.conventions, the per-pixel formulas both backends implement).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

if TYPE_CHECKING:
    from mfpipe.sources.keys import LayerKeys


@dataclass(frozen=True)
class CameraSetup:
    """The camera in the prepared scene's local frame (float64)."""

    eye: np.ndarray
    target: np.ndarray
    view: np.ndarray
    proj: np.ndarray
    near: float
    far: float
    fov: float
    target_distance: float
    """Distance from the eye to the target (the lens focus unless an effect sets another)."""
    proj_scale: float
    """Pixels per world unit at view depth 1: H / (2 tan(fov / 2))."""
    notes: tuple[str, ...] = ()
    """What the plan says about the camera (a given near plane that may cut geometry in view)."""


@dataclass(frozen=True)
class LayerExtent:
    """One layer of a prepared scene as `mfpipe plan` lists it (world units, float64)."""

    type: str
    triangles: int
    objects: int
    bounds: np.ndarray
    """(2, 3) min/max of the layer's triangles, world frame."""
    height_range: tuple[float, float] | None = None
    """The height range an auto height mapping resolved to; None when none is auto."""


@dataclass(frozen=True)
class PreparedScene:
    """Geometry ready for a backend, in a float64-re-centred frame (world = local + origin)."""

    positions: np.ndarray
    """(F, 3, 3) float32 vertex positions relative to origin."""
    normals: np.ndarray
    """(F, 3) float32 unit face normals (z up for degenerate faces)."""
    colors: np.ndarray
    """(F, 3) float32 linear albedo per face."""
    origin: np.ndarray
    """(3,) float64 world position of the local frame's origin."""
    data_bounds: np.ndarray
    """(2, 3) float64 min/max of the data layers (no ground), local frame."""
    bounds: np.ndarray
    """(2, 3) float64 min/max of everything drawn, ground included, local frame."""
    objects: int
    """Number of data objects (boxes, cells, meshes)."""
    background: np.ndarray
    """(3,) float32 linear background colour."""
    notes: tuple[str, ...] = ()
    """The data notes (DataWarning messages) of building the layers, in order, each once."""
    keys: tuple[LayerKeys, ...] = ()
    """The legend keys of the layers that map a field (mfpipe.sources.keys), in layer order."""
    layers: tuple[LayerExtent, ...] = ()
    """Each data layer's triangles and extent, in order (the ground is not a layer)."""
    crs: str | None = None
    """The projection the layers share (pyproj's text of it) when a layer was projected: the
    scene is a map (north-up auto camera); None otherwise."""
    lonlat_bounds: tuple[float, float, float, float] | None = None
    """(west, south, east, north) degrees of a map's data; west > east across ±180°."""
    corner_normals: np.ndarray | None = None
    """(F, 3, 3) float32 unit normals at each face's corners (smooth meshes); None when every
    face is flat. A face whose corners all hold its face normal is drawn flat."""
    world: np.ndarray | None = None
    """(F, 3, 3) float64 world positions, kept to re-centre on a moved eye (mfpipe.recentre)."""
    middle: np.ndarray | None = None
    """(3,) float64 world middle of the data: the origin unless re-centred on an eye."""

    @property
    def smooth_faces(self) -> np.ndarray:
        """(F,) bool: the faces whose normal is interpolated from their corners' normals."""
        if self.corner_normals is None:
            return np.zeros(len(self.positions), bool)
        return np.any(self.corner_normals != self.normals[:, None, :], axis=(1, 2))

    @property
    def triangle_count(self) -> int:
        """Number of triangles, ground included."""
        return len(self.positions)


@dataclass(frozen=True)
class Pass:
    """One render pass: its per-frame inputs, the passes it reads, what it writes, and what the
    driver and the scheduler need to know of it without knowing what it draws."""

    name: str
    inputs: tuple[str, ...]
    """The per-frame inputs (varied streams) it re-runs on."""
    reads: tuple[str, ...]
    """The passes whose buffers it reads (it re-runs whenever one of them does)."""
    writes: tuple[str, ...]
    """The buffers it writes; read() gives each back unless it is internal."""
    doc: str
    internal: tuple[str, ...] = ()
    """Writes that read() does not give back."""
    fill: Mapping[str, float] = field(default_factory=dict)
    """Writes that read() fills with this value when the plan has no such pass (no
    occlusion: 1); a write without one is refused then, naming the pass."""
    depends: tuple[str, ...] = ()
    """Changes (mfpipe.plan.CHANGES) besides its effect's own that re-run it: camera, light."""
    size: tuple[int, int] | None = None
    """Its render target's size when it is not the output's (a depth map from the light)."""
    sized_by: str = ""
    """The pipeline field that sets size, for messages (an effect's option)."""

    @property
    def readable(self) -> tuple[str, ...]:
        """The writes read() gives back."""
        return tuple(w for w in self.writes if w not in self.internal)


UniformKind = Literal["float", "int", "vec2", "vec3", "vec4", "mat4"]
"""The types a uniform can have (GLSL's names; warp's float32, int32, vec2..4 and mat44)."""
SHAPES: dict[str, tuple[int, ...]] = {
    "float": (),
    "int": (),
    "vec2": (2,),
    "vec3": (3,),
    "vec4": (4,),
    "mat4": (4, 4),
}
"""The shape of a value of each uniform kind (mat4 row-major)."""


@dataclass(frozen=True)
class Uniform:
    """A typed value a pass receives: its kind and its value, held as Python numbers (a float
    keeps all 64 bits; a backend casts to float32): float or int, a tuple for a vector, a tuple
    of rows for mat4."""

    kind: UniformKind
    value: Any

    def __post_init__(self) -> None:
        shape = np.shape(self.value)
        if SHAPES.get(self.kind) != shape:
            raise TypeError(f"a {self.kind} uniform cannot hold a value of shape {shape}")
        number = int if self.kind == "int" else float
        value = np.asarray(self.value).tolist()
        held = number(value) if not shape else tuple(
            tuple(map(number, row)) if isinstance(row, list) else number(row) for row in value
        )
        object.__setattr__(self, "value", held)


def kind_of(shape: tuple[int, ...]) -> UniformKind:
    """The float uniform kind of a value of this shape (a frame stream's as a uniform)."""
    for kind, kind_shape in SHAPES.items():
        if kind != "int" and kind_shape == tuple(shape):
            return kind  # type: ignore[return-value]
    raise TypeError(f"no uniform kind has the shape {tuple(shape)}")


Slot = Literal["ambient", "sun", "colour"]
"""Where a shading term enters the shade pass's formula (see Term)."""
SLOTS: tuple[Slot, ...] = ("ambient", "sun", "colour")


@dataclass(frozen=True)
class Term:
    """One effect's contribution to shading. The shade pass computes, per covered pixel,

        rgb = albedo * (ambient * A + intensity * max(n . l, 0) * S)

    with A the product of the ambient terms (a visibility of the sky) and S that of the sun
    terms (a visibility of the light), each 1 without such a term (multiplying by an absent
    factor's 1 is exact), then rgb = term(rgb) for each colour term in planning order. Each
    backend finds a term's code by its effect type (GLSL in mfpipe_moderngl.terms, a warp
    function in mfpipe_warp.terms) and composes the planned terms into its shade pass."""

    effect: str
    """The effect type whose code computes the term."""
    slot: Slot
    reads: tuple[str, ...] = ()
    """Buffers of other passes it reads: one of the output's size at the shaded pixel, others
    (a depth map from the light) anywhere."""
    frame: tuple[str, ...] = ()
    """Sample streams it receives each frame as uniforms (of the kind of their shape)."""
    uniforms: Mapping[str, Uniform] = field(default_factory=dict)
    """Its typed uniforms (names unique among the plan's terms)."""

    def signature(self) -> tuple:
        """What the code composed for it depends on (not the uniforms' values)."""
        kinds = tuple((name, u.kind) for name, u in self.uniforms.items())
        return (self.effect, self.slot, self.reads, self.frame, kinds)


@dataclass(frozen=True)
class Stream:
    """A per-frame sample stream as the core or an effect's rule declares it."""

    name: str
    still: np.ndarray
    """One frame's value when nothing jitters the stream (float64); its shape is the stream's
    per-frame shape."""
    doc: str = ""


@dataclass(frozen=True)
class Frame:
    """One intermediate frame's samples, float32, by stream name, as handed to a backend."""

    index: int
    streams: Mapping[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.streams[name]


@dataclass(frozen=True)
class FrameSamples:
    """All frames' samples by stream name, computed once in float64, n first (backends receive
    float32 copies). The core's streams are the camera's and the light's: clip_offset (n, 2),
    the NDC offset 2 * pixel offset / (W, H); lens_offset (n, 2), the view-space lens offset
    factor; light_dir (n, 3), the unit direction towards the light. Effects add the streams
    their rules declare (mfpipe.effects)."""

    streams: Mapping[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.streams[name]

    def __contains__(self, name: object) -> bool:
        return name in self.streams

    def replace(self, given: Mapping[str, np.ndarray]) -> FrameSamples:
        """These samples with the given streams replaced (or added)."""
        return FrameSamples({**self.streams, **given})

    def frame(self, i: int) -> Frame:
        """The float32 samples of frame i."""
        return Frame(i, {name: a[i].astype(np.float32) for name, a in self.streams.items()})


@dataclass(frozen=True)
class Plan:
    """What a backend must do, frame by frame; backends never decide any of it."""

    size: tuple[int, int]
    frames: int
    passes: tuple[Pass, ...]
    varying: frozenset[str]
    samples: FrameSamples
    camera: CameraSetup
    accumulation_format: str
    rounding: str
    rounding_seed: int
    light_intensity: float
    light_ambient: float
    background: np.ndarray
    notes: tuple[str, ...] = field(default_factory=tuple)
    uniforms: Mapping[str, Mapping[str, Uniform]] = field(default_factory=dict)
    """The typed uniforms each pass receives, by pass name, then uniform name."""
    terms: tuple[Term, ...] = ()
    """The shading contributions the shade pass composes, in planning order (see Term)."""
    absent: Mapping[str, float | str] = field(default_factory=dict)
    """Buffers that passes can write but no pass of this plan does: the value read() fills
    each with, or why read() refuses it."""
    scene: Mapping[str, Any] = field(default_factory=dict)
    """The scene's extent, layers and resolved auto values (mfpipe.extent.summary)."""
    window: tuple[int, int, int, int] | None = None
    """(x, y, W, H): the targets of size are the pixels x.. and y.. (y from the bottom row) of
    a W x H image seen through the same camera (a tile, mfpipe.tiles); None: the whole image."""

    @property
    def image(self) -> tuple[int, int, int, int]:
        """The window, (0, 0, *size) for the whole image."""
        return self.window if self.window is not None else (0, 0, *self.size)

    def has(self, name: str) -> bool:
        """Whether the plan contains the pass."""
        return any(p.name == name for p in self.passes)

    def step(self, name: str) -> Pass:
        """The pass of this name (a KeyError naming the plan's passes if it has none)."""
        for p in self.passes:
            if p.name == name:
                return p
        raise KeyError(f"no pass {name!r} in the plan ({', '.join(p.name for p in self.passes)})")

    def writer(self, buffer: str) -> Pass:
        """The pass that writes a buffer."""
        for p in self.passes:
            if buffer in p.writes:
                return p
        raise KeyError(f"no pass of the plan writes {buffer!r}")

    def dirty(self, i: int) -> frozenset[str]:
        """Passes that must run in frame i (all of them in frame 0)."""
        if i == 0:
            return frozenset(p.name for p in self.passes)
        return self.rerun(())

    def rerun(self, touched: Iterable[str], varying: Iterable[str] | None = None) -> frozenset[str]:
        """Passes to run next: those touched, those with an input in varying (the plan's by
        default), every pass that reads one of them, and accumulation (always).

        The one dirty rule: frame i > 0 runs rerun(()); after a change, Renderer.invalidate
        runs rerun(the changed passes, the old and the new plan's varying streams), since a
        pass with varying inputs holds frame n-1's result, not frame 0's.
        """
        touched = set(touched)
        varying = self.varying if varying is None else frozenset(varying)
        run: set[str] = set()
        for p in self.passes:  # passes are in dependency order
            if (
                p.name in touched
                or p.name == "accumulate"
                or varying.intersection(p.inputs)
                or run.intersection(p.reads)
            ):
                run.add(p.name)
        return frozenset(run)

    def describe(self) -> dict:
        """A JSON-ready summary: size, n, passes with per-frame inputs and when they run."""
        once = self.dirty(1) if self.frames > 1 else frozenset()
        return {
            "size": list(self.size),
            "frames": self.frames,
            "accumulation": {"format": self.accumulation_format, "rounding": self.rounding},
            "varying": sorted(self.varying),
            "passes": [
                {
                    "name": p.name,
                    "inputs": list(p.inputs),
                    "reads": list(p.reads),
                    "writes": list(p.writes),
                    "runs": "every frame" if p.name in once else "frame 0 only",
                    "doc": p.doc,
                }
                for p in self.passes
            ],
            "notes": list(self.notes),
            "scene": dict(self.scene),
        }
