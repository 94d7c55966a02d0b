"""The effect rules: one module per effect type, found through the schema's Effect union.

The rule of effect type T is ``RULE`` in module ``mfpipe.effects.T``; RULES holds them in the
order of the union (mfpipe_schemas.effects.Effect), which is the planning order. A new effect is
its schema model in that union plus its rule module here; see base.EffectRule.
"""

from __future__ import annotations

import math
from importlib import import_module
from typing import Any, get_args

from pydantic import BaseModel

from mfpipe.effects.base import KERNEL_SWEEP, Context, Contribution, EffectRule, Sweep
from mfpipe_schemas import Effect, Pipeline

SCHEMAS: tuple[type[BaseModel], ...] = get_args(get_args(Effect)[0])
"""The effect models of the pipeline schema, in the union's order."""
RULES: tuple[EffectRule, ...] = tuple(
    import_module(f"{__name__}.{model.model_fields['type'].default}").RULE for model in SCHEMAS
)
"""Every effect's rule, in planning order."""
BY_TYPE: dict[str, EffectRule] = {rule.type: rule for rule in RULES}


def rule_for(effect: Any) -> EffectRule:
    """The rule of an effect (a schema object or its data)."""
    kind = effect["type"] if isinstance(effect, dict) else effect.type
    return BY_TYPE[kind]


def enabled(pipeline: Pipeline) -> list[tuple[EffectRule, Any]]:
    """(rule, effect) for each enabled effect of the pipeline, in RULES order."""
    return [(rule, e) for rule in RULES if (e := pipeline.effect(rule.type)) is not None]


def image_scaled(data: dict[str, Any], factor: float) -> dict[str, Any]:
    """Pipeline data with each effect's fields that size a pass (EffectRule.image_sized, the
    shadow map) scaled by factor, rounded up and at least the schema's lower bound: drawn at
    factor times the image's width and height, such a pass keeps its texels per pixel."""
    effects = []
    for effect in data.get("effects", []):
        rule, effect = rule_for(effect), dict(effect)
        for name in rule.image_sized():
            if name in effect:
                least = lower_bound(rule.schema, name)
                effect[name] = max(least, math.ceil(effect[name] * factor))
        effects.append(effect)
    return {**data, "effects": effects}


def lower_bound(schema: type[BaseModel], name: str) -> int:
    """The least value the schema allows for an integer field (its `ge`, else 1)."""
    bounds = [m.ge for m in schema.model_fields[name].metadata if getattr(m, "ge", None)]
    return int(max(bounds, default=1))


def varying(pipeline: Pipeline) -> list[tuple[EffectRule, Any]]:
    """(rule, effect) for each enabled effect that varies something per frame."""
    return [(rule, e) for rule, e in enabled(pipeline) if rule.varying(e, pipeline)]


__all__ = [
    "BY_TYPE",
    "KERNEL_SWEEP",
    "RULES",
    "SCHEMAS",
    "Context",
    "Contribution",
    "EffectRule",
    "Sweep",
    "enabled",
    "image_scaled",
    "lower_bound",
    "rule_for",
    "varying",
]
