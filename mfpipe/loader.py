"""Load a pipeline (YAML, JSON, a mesh file or a dict); errors are ``path.to.field: message``.

Files are parsed safely (YAML without object construction) and within fixed bounds, so a hostile
or broken file gives a PipelineError, never a hang or unbounded memory: at most MAX_BYTES bytes,
MAX_DEPTH levels of nesting, MAX_ALIASES uses of YAML aliases and MAX_NODES values once aliases
are expanded (the "billion laughs" document is refused before it is expanded). A key given
twice in one mapping is an error naming both lines, and a syntax error names its line and column.

A mesh file (any extension trimesh reads as a mesh: .ply, .obj, .stl, .off, .glb, ...) loads as
the built-in default pipeline with that mesh in place of the generated city (see default.py).
"""

from __future__ import annotations

import bisect
import json
import re
import stat
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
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


def _child(node: yaml.Node | None, part: Any) -> yaml.Node | None:
    """The node under a mapping key or at a list index, or None."""
    if isinstance(node, yaml.MappingNode):
        key = str(part)
        return next(
            (v for k, v in node.value if isinstance(k, yaml.ScalarNode) and k.value == key), None
        )
    if isinstance(node, yaml.SequenceNode) and isinstance(part, int):
        return node.value[part] if 0 <= part < len(node.value) else None
    return None


def _mark_of(root: yaml.Node | None, path: Sequence[Any]) -> str:
    """' (line L, column C)' of the node at path, or '' when unknown."""
    node = root
    for part in path:
        node = _child(node, part)
        if node is None:
            return ""
    return _mark(node)


def _mark_near(root: yaml.Node | None, path: Sequence[Any]) -> str:
    """' (line L, column C)' of the node at path or, where the file leaves it out (a default),
    of the deepest node above it that the file gives; '' when the file gives none."""
    node, found = root, None
    for part in path:
        node = _child(node, part)
        if node is None:
            break
        found = node
    return _mark(found)


def printable(text: str) -> str:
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
        lines.append(printable(f"{where}: {message}{_mark_of(marks, path)}"))
    return cut(list(dict.fromkeys(lines)))


def cut(issues: list[str]) -> list[str]:
    """The first MAX_ISSUES issues, and a count of the rest."""
    if len(issues) > MAX_ISSUES:
        return [*issues[:MAX_ISSUES], f"(and {len(issues) - MAX_ISSUES} more errors)"]
    return issues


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


def _one_line(exc: Exception) -> str:
    """An exception's message on one line (YAML errors span several)."""
    return " ".join(str(exc).split())


def _parse_json(text: str, source: str) -> Any:
    """JSON text as Python values, within the bounds; a key given twice in an object is an error."""
    repeated = False

    def pairs(items: list[tuple[str, Any]]) -> dict[str, Any]:
        nonlocal repeated
        mapping = dict(items)
        repeated = repeated or len(mapping) < len(items)
        return mapping

    try:
        data = json.loads(text, object_pairs_hook=pairs)
    except RecursionError:
        raise PipelineError(source, [f"(file): nested deeper than {MAX_DEPTH} levels"]) from None
    except ValueError as exc:  # JSONDecodeError, and integers beyond Python's digit limit
        raise PipelineError(source, [f"(file): not valid JSON: {_one_line(exc)}"]) from None
    check_values(data, source)
    if repeated:
        raise PipelineError(source, cut(json_duplicate_keys(text)))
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


def _at(line: int, column: int) -> str:
    """' (line L, column C)' of 0-based line and column."""
    return f" (line {line + 1}, column {column + 1})"


def _index_at(text: str, position: int, character: int) -> int:
    """The character index of a ReaderError's position: libyaml counts UTF-8 bytes, PyYAML's
    Python reader characters."""
    if 0 <= position < len(text) and ord(text[position]) == character:
        return position
    return len(text.encode("utf-8")[:position].decode("utf-8", errors="ignore"))


def _tab_problem(exc: yaml.MarkedYAMLError, text: str) -> str | None:
    """What to say where a YAML error stands on a tab (YAML forbids tabs in indentation)."""
    mark = exc.problem_mark
    if mark is None or not 0 <= mark.index < len(text):
        return None
    if text[mark.index] != "\t" and "tab" not in (exc.problem or ""):
        return None
    start = max(text.rfind(c, 0, mark.index) for c in "\n\r\x85\u2028\u2029") + 1
    if text[start : mark.index].strip(" \t"):
        return "a tab between tokens: YAML separates them with spaces, not tabs; use spaces"
    return "a tab in the indentation: YAML does not allow tabs for indentation; use spaces"


def yaml_problem(exc: yaml.YAMLError, text: str) -> str:
    """A YAML error in one line that names its line and column in the file (PyYAML's own
    message names the source '<unicode string>', which tells the user nothing)."""
    if isinstance(exc, yaml.MarkedYAMLError) and exc.problem:
        mark = exc.problem_mark
        where = _at(mark.line, mark.column) if mark is not None else ""
        tab = _tab_problem(exc, text)
        if tab is not None:
            return f"{tab}{where}"
        context = ""
        if exc.context:
            context = f", {exc.context}"
            start = exc.context_mark
            if start is not None and (mark is None or start.index != mark.index):
                context += f" from line {start.line + 1}, column {start.column + 1}"
        return " ".join(f"{exc.problem}{context}{where}".split())
    if isinstance(exc, yaml.reader.ReaderError):
        index = _index_at(text, exc.position, exc.character)
        line = text.count("\n", 0, index)
        column = index - (text.rfind("\n", 0, index) + 1)
        code = f" U+{exc.character:04X}" if isinstance(exc.character, int) else ""
        return f"unacceptable character{code}: {exc.reason}{_at(line, column)}"
    return re.sub(r'\s*in "<unicode string>",? ?', " ", _one_line(exc)).strip()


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
        repeated = duplicate_keys(root)
        if repeated:
            raise PipelineError(source, cut(repeated))
        return loader.construct_document(root), root
    except yaml.YAMLError as exc:
        raise PipelineError(
            source, [f"(file): not valid YAML: {yaml_problem(exc, text)}"]
        ) from None
    except ValueError as exc:  # an integer beyond Python's digit limit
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


def _regular_file(path: Path) -> None:
    """A PipelineError unless path is a regular file."""
    try:
        info = path.stat()
    except OSError as exc:
        raise PipelineError(str(path), [f"(file): cannot be read: {exc}"]) from exc
    if not stat.S_ISREG(info.st_mode):
        raise PipelineError(str(path), ["(file): not a regular file"])


def read_text(path: Path) -> str:
    """The text of a pipeline file: a regular file of at most MAX_BYTES bytes of UTF-8."""
    _regular_file(path)
    try:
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


PIPELINE_SUFFIXES = frozenset({".yaml", ".yml", ".json"})
"""Suffixes that are always pipeline files (trimesh reads .json too)."""


@cache
def mesh_suffixes() -> frozenset[str]:
    """Suffixes of the files trimesh reads as a mesh ('.ply', '.obj', '.glb', ...)."""
    from trimesh.exchange.load import mesh_formats

    return frozenset(f".{name.lower()}" for name in mesh_formats()) - PIPELINE_SUFFIXES


def is_mesh_file(path: Path) -> bool:
    """Whether a path names a mesh (by its extension) rather than a pipeline file."""
    suffix = path.suffix.lower()
    return bool(suffix) and suffix not in PIPELINE_SUFFIXES and suffix in mesh_suffixes()


@dataclass(frozen=True)
class Loaded:
    """A validated pipeline and where its values stand in the file it came from."""

    pipeline: Pipeline
    source: str
    """The file (or '<dict>'), as errors name it."""
    marks: yaml.Node | None = None
    """The YAML node tree of the file (None for JSON, dicts and meshes)."""

    def where(self, path: Sequence[Any]) -> str:
        """' (line L, column C)' of the value at a field path (or of the nearest value above it
        that the file gives), '' where the file gives no lines."""
        return _mark_near(self.marks, path)


def load_with_marks(source: str | Path | dict | Pipeline) -> Loaded:
    """Like load, and with the YAML node tree that tells where each value stands."""
    if isinstance(source, Pipeline):
        return Loaded(source, "<pipeline>")
    if isinstance(source, dict):
        return Loaded(validate(source), "<dict>")
    path = Path(source)
    if is_mesh_file(path):
        from .default import mesh_pipeline

        _regular_file(path)
        return Loaded(mesh_pipeline(path), str(path))
    text = read_text(path)
    data, marks = parse_text(text, str(path))
    return Loaded(validate(data, str(path), path.resolve().parent, marks), str(path), marks)


def load(source: str | Path | dict | Pipeline) -> Pipeline:
    """A Pipeline from a YAML/JSON file path, a mesh file (drawn with the default pipeline's
    effects and camera, see default.mesh_pipeline), a dict, or a Pipeline (returned as is)."""
    return load_with_marks(source).pipeline
