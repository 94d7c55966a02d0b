"""Load a pipeline from YAML, JSON or a dict, with errors as ``path.to.field: message``.

Files are parsed safely (YAML without object construction) and within fixed bounds, so a hostile
or broken file gives a PipelineError, never a hang or unbounded memory: at most MAX_BYTES bytes,
MAX_DEPTH levels of nesting, MAX_ALIASES uses of YAML aliases and MAX_NODES values once aliases
are expanded (the "billion laughs" document is refused before it is expanded).
"""

from __future__ import annotations

import json
import stat
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from .errors import PipelineError
from .schemas import Pipeline

MAX_BYTES = 4 * 1024 * 1024
"""Largest pipeline file, bytes (large data belongs in data files, which a layer reads)."""
MAX_DEPTH = 64
"""Deepest nesting of mappings and lists (a pipeline needs about 8)."""
MAX_ALIASES = 1000
"""Most uses of YAML aliases (*name) in one file."""
MAX_NODES = 200_000
"""Most values (mapping keys, values and list items) after expanding YAML aliases (inline
data beyond this belongs in a data file: CSV, GeoJSON, a mesh, or the generated layer)."""
MAX_ISSUES = 50
"""Validation errors listed in full; the rest are counted."""

YAML_LOADER: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's safe loader when PyYAML has it (faster; nesting bounded in C), else the Python one."""

_UNION_LABELS = frozenset(
    {"float", "int", "str", "bool", "none", "bytes", "list", "dict", "tuple", "set"}
)
"""Names pydantic gives the primitive members of a plain union in an error location."""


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
        elif isinstance(part, str) and (part[:1].isupper() or "[" in part or part in _UNION_LABELS):
            continue  # the member name of a plain union (BoxColumns, float, list[Box], ...)
        else:
            node = None  # a missing key: nothing below it in the data
        shown.append(part)
    return shown


def _mark(node: yaml.Node | None) -> str:
    """' (line L, column C)' of a YAML node, or '' without one."""
    if node is None or node.start_mark is None:
        return ""
    return f" (line {node.start_mark.line + 1}, column {node.start_mark.column + 1})"


def _mark_of(root: yaml.Node | None, path: list[Any]) -> str:
    """' (line L, column C)' of the node at path, or '' when unknown."""
    node = root
    for part in path:
        if isinstance(node, yaml.MappingNode):
            key = str(part)
            node = next(
                (v for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.value == key),
                None,
            )
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            node = node.value[part] if 0 <= part < len(node.value) else None
        else:
            node = None
        if node is None:
            return ""
    return _mark(node)


def _printable(text: str) -> str:
    """Text with control characters escaped, so each issue stays on one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def format_errors(error: ValidationError, data: Any, marks: yaml.Node | None = None) -> list[str]:
    """One ``path.to.field: message`` per error, with the YAML line and column when known."""
    lines: list[str] = []
    items = error.errors(include_url=False)
    for item in items:
        path = _field_path(tuple(item["loc"]), data)
        where = ".".join(str(p) for p in path) or "(top level)"
        message = item["msg"].removeprefix("Value error, ")
        lines.append(_printable(f"{where}: {message}{_mark_of(marks, path)}"))
    lines = list(dict.fromkeys(lines))
    if len(lines) > MAX_ISSUES:
        lines = [*lines[:MAX_ISSUES], f"(and {len(lines) - MAX_ISSUES} more errors)"]
    return lines


def _children(node: yaml.Node) -> list[yaml.Node]:
    """The nodes directly inside a YAML node (keys and values of a mapping)."""
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def check_nodes(root: yaml.Node, source: str) -> None:
    """Refuse a YAML node graph beyond the depth, alias and expanded-size bounds, or recursive.

    Aliases make the composed graph share nodes; the walk visits each node once and sums the
    expanded sizes, so a billion-laughs document costs its own size, not its expansion.
    """
    size: dict[int, int] = {}
    height: dict[int, int] = {}
    entered: set[int] = set()
    aliases = 0
    stack: list[tuple[yaml.Node, int, bool]] = [(root, 1, False)]
    while stack:
        node, depth, leaving = stack.pop()
        key = id(node)
        if leaving:
            children = _children(node)
            size[key] = 1 + sum(size[id(c)] for c in children)
            height[key] = 1 + max((height[id(c)] for c in children), default=0)
            if size[key] > MAX_NODES:
                raise PipelineError(
                    source,
                    [
                        f"(file): more than {MAX_NODES} values once aliases are expanded"
                        f"{_mark(node)}"
                    ],
                )
            continue
        if key in size:  # a node met again: an alias of a complete node
            aliases += 1
            if aliases > MAX_ALIASES:
                raise PipelineError(
                    source, [f"(file): more than {MAX_ALIASES} uses of YAML aliases{_mark(node)}"]
                )
            if depth + height[key] - 1 > MAX_DEPTH:
                raise PipelineError(
                    source, [f"(file): nested deeper than {MAX_DEPTH} levels{_mark(node)}"]
                )
            continue
        if key in entered:
            raise PipelineError(
                source, [f"(file): a YAML alias refers to a node that contains it{_mark(node)}"]
            )
        if depth > MAX_DEPTH:
            raise PipelineError(
                source, [f"(file): nested deeper than {MAX_DEPTH} levels{_mark(node)}"]
            )
        entered.add(key)
        stack.append((node, depth, True))
        stack.extend((child, depth + 1, False) for child in reversed(_children(node)))


def check_values(data: Any, source: str) -> None:
    """Refuse parsed data (JSON) nested deeper than MAX_DEPTH or with more than MAX_NODES values."""
    count = 0
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        count += 1
        if depth > MAX_DEPTH:
            raise PipelineError(source, [f"(file): nested deeper than {MAX_DEPTH} levels"])
        if count > MAX_NODES:
            raise PipelineError(source, [f"(file): more than {MAX_NODES} values"])
        if isinstance(value, dict):
            stack.extend((v, depth + 1) for pair in value.items() for v in pair)
        elif isinstance(value, list):
            stack.extend((v, depth + 1) for v in value)


def _one_line(exc: Exception) -> str:
    """An exception's message on one line (YAML errors span several)."""
    return " ".join(str(exc).split())


def _parse_json(text: str, source: str) -> Any:
    """JSON text as Python values, within the bounds."""
    try:
        data = json.loads(text)
    except RecursionError:
        raise PipelineError(source, [f"(file): nested deeper than {MAX_DEPTH} levels"]) from None
    except ValueError as exc:  # JSONDecodeError, and integers beyond Python's digit limit
        raise PipelineError(source, [f"(file): not valid JSON: {_one_line(exc)}"]) from None
    check_values(data, source)
    return data


_NODE_EVENTS = (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent, yaml.AliasEvent)


def _count_events(text: str, source: str) -> None:
    """Refuse YAML nested deeper than MAX_DEPTH or with more than MAX_NODES values while it is
    scanned, before a node tree is built (scanning is several times faster than composing,
    and stopping at the depth bound keeps the Python scanner's per-level cost bounded)."""
    count = depth = 0
    for event in yaml.parse(text, Loader=YAML_LOADER):
        if isinstance(event, yaml.CollectionEndEvent):
            depth -= 1
        elif isinstance(event, _NODE_EVENTS):
            count += 1
            depth += isinstance(event, yaml.CollectionStartEvent)
            where = f" (line {event.start_mark.line + 1})" if event.start_mark else ""
            if count > MAX_NODES:
                raise PipelineError(source, [f"(file): more than {MAX_NODES} values{where}"])
            if depth > MAX_DEPTH:
                raise PipelineError(
                    source, [f"(file): nested deeper than {MAX_DEPTH} levels{where}"]
                )


def _parse_yaml(text: str, source: str) -> tuple[Any, yaml.Node | None]:
    """YAML text as Python values (safe: plain data only) and its node tree, within the bounds."""
    loader = None
    try:
        loader = YAML_LOADER(text)  # the Python reader checks the characters here already
        _count_events(text, source)
        try:
            root = loader.get_single_node()
        except RecursionError:
            raise PipelineError(
                source, [f"(file): nested deeper than {MAX_DEPTH} levels"]
            ) from None
        if root is None:
            return None, None
        check_nodes(root, source)
        return loader.construct_document(root), root
    except (yaml.YAMLError, ValueError) as exc:  # ValueError: an integer beyond the digit limit
        raise PipelineError(source, [f"(file): not valid YAML: {_one_line(exc)}"]) from None
    finally:
        if loader is not None:
            loader.dispose()


def parse_text(text: str, source: str) -> tuple[Any, yaml.Node | None]:
    """Parse YAML or JSON text safely (no object construction); errors become PipelineError."""
    if len(text) > MAX_BYTES:
        raise PipelineError(source, [f"(file): longer than {MAX_BYTES} characters"])
    if source.endswith(".json"):
        return _parse_json(text, source), None
    return _parse_yaml(text, source)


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


def read_text(path: Path) -> str:
    """The text of a pipeline file: a regular file of at most MAX_BYTES bytes of UTF-8."""
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise PipelineError(str(path), ["(file): not a regular file"])
        with path.open("rb") as handle:
            raw = handle.read(MAX_BYTES + 1)
    except OSError as exc:
        raise PipelineError(str(path), [f"(file): cannot be read: {exc}"]) from exc
    if len(raw) > MAX_BYTES:
        raise PipelineError(str(path), [f"(file): larger than {MAX_BYTES} bytes"])
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise PipelineError(str(path), [f"(file): cannot be read: not UTF-8 ({exc})"]) from exc


def load(source: str | Path | dict | Pipeline) -> Pipeline:
    """A Pipeline from a YAML/JSON file path, a dict, or a Pipeline (returned as is)."""
    if isinstance(source, Pipeline):
        return source
    if isinstance(source, dict):
        return validate(source)
    path = Path(source)
    text = read_text(path)
    data, marks = parse_text(text, str(path))
    return validate(data, str(path), path.resolve().parent, marks)
