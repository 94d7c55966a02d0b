"""Bounds on pipeline files, so a hostile or broken one is an error, never a hang or unbounded
memory: at most MAX_BYTES bytes, MAX_DEPTH levels of nesting, MAX_ALIASES uses of YAML aliases
and MAX_NODES values once aliases are expanded (the "billion laughs" document is refused before
it is expanded).
"""

from __future__ import annotations

from typing import Any

import yaml

from mfpipe.errors import PipelineError
from mfpipe.yaml_marks import mark

MAX_BYTES = 4 * 1024 * 1024
"""Largest pipeline file, bytes (large data belongs in data files, which a layer reads)."""

MAX_DEPTH = 64
"""Deepest nesting of mappings and lists (a pipeline needs about 8)."""

MAX_ALIASES = 1000
"""Most uses of YAML aliases (*name) in one file."""

MAX_NODES = 200_000
"""Most values (mapping keys, values and list items) after expanding YAML aliases (inline
data beyond this belongs in a data file: CSV, GeoJSON, a mesh, or the generated layer)."""

YAML_LOADER: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
"""libyaml's safe loader when PyYAML has it (faster; nesting bounded in C), else the Python one."""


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
                    [f"(file): more than {MAX_NODES} values once aliases are expanded{mark(node)}"],
                )
            continue
        if key in size:  # a node met again: an alias of a complete node
            aliases += 1
            if aliases > MAX_ALIASES:
                raise PipelineError(
                    source, [f"(file): more than {MAX_ALIASES} uses of YAML aliases{mark(node)}"]
                )
            if depth + height[key] - 1 > MAX_DEPTH:
                raise PipelineError(
                    source, [f"(file): nested deeper than {MAX_DEPTH} levels{mark(node)}"]
                )
            continue
        if key in entered:
            raise PipelineError(
                source, [f"(file): a YAML alias refers to a node that contains it{mark(node)}"]
            )
        if depth > MAX_DEPTH:
            raise PipelineError(
                source, [f"(file): nested deeper than {MAX_DEPTH} levels{mark(node)}"]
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


_NODE_EVENTS = (yaml.ScalarEvent, yaml.MappingStartEvent, yaml.SequenceStartEvent, yaml.AliasEvent)


def count_events(text: str, source: str) -> None:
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
