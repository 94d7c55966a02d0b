"""The effect rules: one module per effect, and the registry the planner and the studies read.

A new effect is one module here (its rule) plus its entry in RULES; see base.EffectRule.
"""

from __future__ import annotations

from typing import Any

from mfpipe.effects.antialiasing import AntiAliasingRule
from mfpipe.effects.base import KERNEL_SWEEP, Context, EffectRule, Sweep, Uniforms
from mfpipe.effects.depth_of_field import DepthOfFieldRule
from mfpipe.effects.soft_shadows import SoftShadowsRule
from mfpipe.effects.ssao import SSAORule
from mfpipe.schemas import Pipeline

RULES: tuple[EffectRule, ...] = (
    AntiAliasingRule(),
    DepthOfFieldRule(),
    SSAORule(),
    SoftShadowsRule(),
)
"""Every effect's rule, in planning order (the schema's Effect union has one type per rule)."""
BY_TYPE: dict[str, EffectRule] = {rule.type: rule for rule in RULES}


def rule_for(effect: Any) -> EffectRule:
    """The rule of an effect (a schema object or its data)."""
    kind = effect["type"] if isinstance(effect, dict) else effect.type
    return BY_TYPE[kind]


def enabled(pipeline: Pipeline) -> list[tuple[EffectRule, Any]]:
    """(rule, effect) for each enabled effect of the pipeline, in RULES order."""
    return [(rule, e) for rule in RULES if (e := pipeline.effect(rule.type)) is not None]


def varying(pipeline: Pipeline) -> list[tuple[EffectRule, Any]]:
    """(rule, effect) for each enabled effect that varies something per frame."""
    return [(rule, e) for rule, e in enabled(pipeline) if rule.varying(e, pipeline)]


__all__ = [
    "BY_TYPE",
    "KERNEL_SWEEP",
    "RULES",
    "Context",
    "EffectRule",
    "Sweep",
    "Uniforms",
    "enabled",
    "rule_for",
    "varying",
]
