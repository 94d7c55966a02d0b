"""Keys given twice in one YAML mapping or JSON object, named with both lines."""

from __future__ import annotations

import bisect
import json
import re
from typing import Any

import yaml

from mfpipe.yaml_marks import printable

MERGE_TAG = "tag:yaml.org,2002:merge"
"""The tag of YAML's merge key `<<` (its keys may be overridden: that is not a duplicate)."""


def _dotted(path: tuple[Any, ...]) -> str:
    """A linked path (parent, part) as 'a.b.0.c'."""
    parts: list[str] = []
    while path:
        path, part = path
        parts.append(str(part))
    return ".".join(reversed(parts))


def _repeated(first: tuple[int, int], again: tuple[int, int]) -> str:
    """The message of a key given twice, at (line, column) first and again (1-based); the
    columns are named where both stand on one line."""
    if first[0] == again[0]:
        return f"duplicate key (line {first[0]}, column {first[1]} and column {again[1]})"
    return f"duplicate key (line {first[0]} and line {again[0]})"


def duplicate_keys(root: yaml.Node) -> list[str]:
    """'path.to.key: duplicate key (line A and line B)' for each key a YAML mapping gives twice,
    in file order (keys compare by their resolved tag and text: `frames` and `"frames"` match).

    Each node is visited once (aliases share nodes), so the cost is the document's own size."""
    found: list[tuple[tuple[int, int], str]] = []
    visited: set[int] = set()
    stack: list[tuple[yaml.Node, tuple[Any, ...]]] = [(root, ())]
    while stack:
        node, path = stack.pop()
        if id(node) in visited:
            continue
        visited.add(id(node))
        if isinstance(node, yaml.MappingNode):
            first: dict[tuple[str, str], tuple[int, int]] = {}
            for key, value in node.value:
                name = key.value if isinstance(key, yaml.ScalarNode) else "?"
                if isinstance(key, yaml.ScalarNode) and key.tag != MERGE_TAG:
                    here = (key.start_mark.line + 1, key.start_mark.column + 1)
                    earlier = first.get((key.tag, key.value))
                    if earlier is not None:
                        text = f"{_dotted((path, name))}: {_repeated(earlier, here)}"
                        found.append((here, printable(text)))
                    else:
                        first[key.tag, key.value] = here
                stack.append((value, (path, name)))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((item, (path, k)) for k, item in enumerate(node.value))
    return [text for _, text in sorted(found)]


_JSON_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[{}\[\],:]')
"""The strings and punctuation of JSON text (numbers and literals are left out)."""


def json_duplicate_keys(text: str) -> list[str]:
    """'path.to.key: duplicate key (line A and line B)' for each key a JSON object gives twice
    (text is valid JSON: it parsed). One pass over its tokens, tracking the path."""
    breaks = [m.start() for m in re.finditer("\n", text)]
    issues: list[str] = []
    # per open object or array: [current key or index, first line of each key (objects), key next]
    stack: list[list[Any]] = []
    for match in _JSON_TOKEN.finditer(text):
        token = match.group()
        if token == "{":
            stack.append([None, {}, True])
        elif token == "[":
            stack.append([0, None, False])
        elif token in "]}":
            stack.pop()
        elif token == ",":
            top = stack[-1]
            if top[1] is None:
                top[0] += 1
            else:
                top[2] = True
        elif token == ":":
            stack[-1][2] = False
        elif stack and stack[-1][2]:  # a string where an object's key stands
            top = stack[-1]
            top[0], top[2] = json.loads(token), False
            line = bisect.bisect_left(breaks, match.start())
            here = (line + 1, match.start() - (breaks[line - 1] + 1 if line else 0) + 1)
            if top[0] in top[1]:
                where = ".".join(str(frame[0]) for frame in stack)
                issues.append(printable(f"{where}: {_repeated(top[1][top[0]], here)}"))
            else:
                top[1][top[0]] = here
    return issues
