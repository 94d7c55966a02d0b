"""Pydantic models of an mfpipe pipeline: pure data, strict, with units in every field's docs."""

from mfpipe_schemas.effects import SSAO, AntiAliasing, DepthOfField, Effect, SoftShadows
from mfpipe_schemas.kernel import CameraKernel, Kernel, SpiralKernel
from mfpipe_schemas.layers import Box, BoxColumns, BoxesLayer, Layer, MeshLayer
from mfpipe_schemas.pipeline import Accumulation, Agreement, Output, Pipeline
from mfpipe_schemas.scene import Camera, Ground, Light, Scene

__all__ = [
    "SSAO",
    "Accumulation",
    "Agreement",
    "AntiAliasing",
    "Box",
    "BoxColumns",
    "BoxesLayer",
    "Camera",
    "CameraKernel",
    "DepthOfField",
    "Effect",
    "Ground",
    "Kernel",
    "Layer",
    "Light",
    "MeshLayer",
    "Output",
    "Pipeline",
    "Scene",
    "SoftShadows",
    "SpiralKernel",
]


def json_schema_text() -> str:
    """The pipeline's JSON Schema as stable, indented text (what `mfpipe schema` prints)."""
    import json

    return json.dumps(Pipeline.model_json_schema(), indent=2, sort_keys=True) + "\n"
