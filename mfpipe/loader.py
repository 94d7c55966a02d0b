"""Load a pipeline from YAML, JSON or a dict, with errors as ``path.to.field: message``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from .errors import PipelineError
from .schemas import Pipeline


def _field_path(loc: tuple[Any, ...], data: Any) -> list[Any]:
    """The error location as it stands in the data: union members and type tags dropped."""
    shown: list[Any] = []
    node = data
    tagged = None  # the node whose discriminator tag was already passed
    for part in loc:
        if isinstance(node, dict) and part == node.get("type") and tagged is not node:
            tagged = node
            continue  # the discriminator tag of a tagged union (it can equal a key's name)
        if (isinstance(node, dict) and part in node) or (
            isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)
        ):
            node = node[part]
        elif isinstance(part, str) and (part[:1].isupper() or "[" in part):
            continue  # the member name of a plain union (BoxColumns, list[Box], ...)
        else:
            node = None  # a missing key: nothing below it in the data
        shown.append(part)
    return shown


def _yaml_marks(text: str) -> yaml.Node | None:
    """The YAML node tree (for line and column of errors), or None if it does not compose."""
    try:
        return yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return None


def _mark_of(root: yaml.Node | None, path: list[Any]) -> str:
    """' (line L, column C)' of the node at path, or '' when unknown."""
    node = root
    for part in path:
        if isinstance(node, yaml.MappingNode):
            node = next((v for k, v in node.value if k.value == str(part)), None)
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            node = node.value[part] if part < len(node.value) else None
        else:
            node = None
        if node is None:
            return ""
    if node is None:
        return ""
    return f" (line {node.start_mark.line + 1}, column {node.start_mark.column + 1})"


def format_errors(error: ValidationError, data: Any, marks: yaml.Node | None = None) -> list[str]:
    """One ``path.to.field: message`` per error, with the YAML line and column when known."""
    lines = []
    for item in error.errors(include_url=False):
        path = _field_path(tuple(item["loc"]), data)
        where = ".".join(str(p) for p in path) or "(top level)"
        message = item["msg"].removeprefix("Value error, ")
        lines.append(f"{where}: {message}{_mark_of(marks, path)}")
    return list(dict.fromkeys(lines))


def parse_text(text: str, source: str) -> tuple[Any, yaml.Node | None]:
    """Parse YAML or JSON text safely (no object construction); errors become PipelineError."""
    if source.endswith(".json"):
        try:
            return json.loads(text), None
        except json.JSONDecodeError as exc:
            raise PipelineError(source, [f"(file): not valid JSON: {exc}"]) from exc
    try:
        return yaml.safe_load(text), _yaml_marks(text)
    except yaml.YAMLError as exc:
        raise PipelineError(source, [f"(file): not valid YAML: {exc}"]) from exc


def validate(
    data: Any, source: str = "<dict>", base_dir: Path | None = None, marks: yaml.Node | None = None
) -> Pipeline:
    """Validate parsed data as a Pipeline; relative paths resolve against base_dir."""
    if not isinstance(data, dict):
        kind = "empty" if data is None else type(data).__name__
        raise PipelineError(source, [f"(top level): a pipeline is a mapping, this is {kind}"])
    try:
        return Pipeline.model_validate(data, context={"base_dir": base_dir})
    except ValidationError as exc:
        raise PipelineError(source, format_errors(exc, data, marks)) from None


def load(source: str | Path | dict | Pipeline) -> Pipeline:
    """A Pipeline from a YAML/JSON file path, a dict, or a Pipeline (returned as is)."""
    if isinstance(source, Pipeline):
        return source
    if isinstance(source, dict):
        return validate(source)
    path = Path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise PipelineError(str(path), [f"(file): cannot be read: {exc}"]) from exc
    data, marks = parse_text(text, str(path))
    return validate(data, str(path), path.resolve().parent, marks)
