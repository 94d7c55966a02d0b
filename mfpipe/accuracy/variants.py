"""What the study renders: stacks of effects, the options each sweep sets, and the `off` baseline.

Every stack is each enabled effect alone plus all of them together ('all'). A sweep is an option
that trades accuracy for time: the kernel, the accumulation format, or an effect's own (read
from its rule). Every sweep also gets the setting `off`: the effects it concerns removed, so a
reader sees what simulating them buys. Nothing here names an effect.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

from mfpipe import effects
from mfpipe.effects import KERNEL_SWEEP, Sweep
from mfpipe.loader import validate
from mfpipe.scheduler import with_overrides
from mfpipe_schemas import Pipeline

ALL = "all"
"""The stack of every enabled effect together: the pipeline as written."""
OFF = "off"
"""The setting of a sweep with its effects not simulated at all."""
FORMATS = (
    ("rgba8", "nearest"),
    ("rgba8", "stochastic"),
    ("rgba16f", "nearest"),
    ("rgba32f", "nearest"),
)
EFFECT_SWEEPS: dict[str, Sweep] = {
    sweep.name: sweep for rule in effects.RULES for sweep in rule.sweeps
}
"""The effects' own sweeps (their rules'), by name; effects sharing one are swept together."""
SWEEPS = (KERNEL_SWEEP.name, "format", *(n for n in EFFECT_SWEEPS if n != KERNEL_SWEEP.name))
"""Every sweep, in report order: the kernel, the accumulation format, then the effects' own."""


def at_size(pipeline: Pipeline, size: tuple[int, int] | None) -> Pipeline:
    """The pipeline a study of it renders: at its output size (when given), with the fields
    that size a pass (the shadow map) scaled with the image, so that texels per pixel stay as
    written and a small study measures what the pipeline's own size shows (a 2048 map drawn
    for a 128x72 image would be exact where the 960x540 image is not, and most of its time)."""
    if size is None or tuple(size) == tuple(pipeline.output.size):
        return pipeline
    width, height = pipeline.output.size
    factor = math.sqrt(size[0] * size[1] / (width * height))
    data = effects.image_scaled(with_overrides(pipeline, None, size).model_dump(), factor)
    return validate(data, f"the study's size {size[0]}x{size[1]}")


def stacks(pipeline: Pipeline) -> dict[str, dict]:
    """Each enabled effect alone, and all of them together ('all'), as pipeline data."""
    data = pipeline.model_dump()
    enabled = [e for e in data["effects"] if e["enabled"]]
    out = {e["type"]: {**data, "effects": [e]} for e in enabled}
    if len(enabled) > 1:
        out[ALL] = {**data, "effects": enabled}
    return out


def _has(effect: dict, sweep: str) -> bool:
    """Whether the effect's rule sweeps this option (every effect is in the format sweep)."""
    return sweep == "format" or any(s.name == sweep for s in effects.rule_for(effect).sweeps)


def _swept(data: dict, sweep: Sweep, option: object) -> dict:
    """The stack with the option set on every effect whose rule has this sweep."""
    swept = [sweep.apply(e, option) if _has(e, sweep.name) else e for e in data["effects"]]
    return {**data, "effects": swept}


def without(data: dict, sweep: str) -> dict:
    """The stack with the effects that this sweep concerns removed (the `off` setting)."""
    return {**data, "effects": [e for e in data["effects"] if not _has(e, sweep)]}


def options(data: dict, sweep: Sweep, costlier: bool = True) -> tuple:
    """The options of a sweep the study renders: all of them, or without costlier those of an
    option that moves the limit up to the stack's as written (the more accurate and costlier
    ones, such as a larger shadow map, are left to `mfpipe accuracy --full`)."""
    written = _option(data, sweep)
    values = sweep.values(written, _least(data, sweep))
    if costlier or not moves(data, sweep) or written is None:
        return values
    return tuple(o for o in values if o <= written) or (written,)


def _least(data: dict, sweep: Sweep) -> int:
    """The least value a relative sweep may set: the schema's bound of its field (1 else)."""
    if sweep.relative:
        for effect in data["effects"]:
            if _has(effect, sweep.name):
                return effects.lower_bound(effects.rule_for(effect).schema, sweep.path[0])
    return 1


def variants(
    data: dict, sweeps: tuple[str, ...], costlier: bool = True
) -> Iterator[tuple[str, str, dict]]:
    """(sweep, setting, pipeline data) for every option of the requested sweeps that applies
    (see options), and `off` for each; the pipeline as written ('base') when no sweep
    applies."""
    own = {s.name for e in data["effects"] for s in effects.rule_for(e).sweeps}
    swept = False
    for name in SWEEPS:
        if name not in sweeps or (name != "format" and name not in own):
            continue
        swept = True
        if name == "format":
            for fmt, rounding in FORMATS:
                accumulation = {"format": fmt, "rounding": rounding, "seed": 0}
                yield "format", f"{fmt} {rounding}", {**data, "accumulation": accumulation}
        else:
            sweep = EFFECT_SWEEPS[name]
            for option in options(data, sweep, costlier):
                yield name, sweep.label.format(option), _swept(data, sweep, option)
        yield name, OFF, without(data, name)
    if not swept:
        yield "base", "as written", data


def reference_data(data: dict, costlier: bool = True) -> dict:
    """What every variant of a stack is measured against: the stack with each option that moves
    the limit (see moves: the shadow map size, SSAO samples above intensity 1) at its most
    accurate setting the study renders (see options), so the errors of all sweeps are errors
    against one image and can be compared (the Pareto front, the budget)."""
    stack = data
    for sweep in EFFECT_SWEEPS.values():
        if moves(data, sweep):
            data = _swept(data, sweep, max(options(stack, sweep, costlier)))
    return data


def moves(data: dict, sweep: Sweep) -> bool:
    """Whether the sweep's option moves the limit of the stack (on an effect that has it)."""
    return any(sweep.moves(e) for e in data["effects"] if _has(e, sweep.name))


def _option(data: dict, sweep: Sweep) -> object | None:
    """The option of a sweep as the data sets it (on its first effect that has the sweep)."""
    for effect in data["effects"]:
        if _has(effect, sweep.name):
            value = effect
            for key in sweep.path:
                value = value[key]
            return value
    return None


def limit_of(variant: dict, stack: dict) -> dict:
    """What a variant converges to: the stack as written with the variant's options that move
    the limit (see moves). Rows are measured against their own estimator's
    limit (the `convergence` truth); an `off` variant, which has none of them, against the
    stack's."""
    data = stack
    for sweep in EFFECT_SWEEPS.values():
        option = _option(variant, sweep) if moves(stack, sweep) else None
        if option is not None and option != _option(stack, sweep):
            data = _swept(data, sweep, option)
    return data


def most_accurate(stack: dict, sweep: str, costlier: bool = True) -> dict | None:
    """The stack with this sweep's option at its most accurate the study renders (see
    options), where the option moves the limit (None otherwise): what an option's own limit is
    compared with (its limit gap)."""
    found = EFFECT_SWEEPS.get(sweep)
    if found is None or not moves(stack, found):
        return None
    return _swept(stack, found, max(options(stack, found, costlier)))


def with_setting(data: dict, sweep: str, setting: str) -> dict:
    """The data with one sweep's setting (as the report labels it) applied, e.g. ('format',
    'rgba16f nearest') or ('ssao_samples', 'm=4'): how a combination of settings is built."""
    if sweep == "format":
        fmt, rounding = setting.split()
        return {**data, "accumulation": {"format": fmt, "rounding": rounding, "seed": 0}}
    found = EFFECT_SWEEPS[sweep]
    option = next(o for o in options(data, found) if found.label.format(o) == setting)
    return _swept(data, found, option)


def settings(data: dict) -> str:
    """The swept options of a variant in one string, e.g. 'kernel=grid format=rgba8/nearest'."""
    accumulation = data["accumulation"]
    parts = {"format": f"{accumulation['format']}/{accumulation['rounding']}"}
    for name, sweep in EFFECT_SWEEPS.items():
        option = _option(data, sweep)
        if option is not None:
            parts[name] = str(option)
    order = [n for n in SWEEPS if n in parts]
    return " ".join(f"{n}={parts[n]}" for n in order)
