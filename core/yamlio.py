"""YAML loading that keeps line numbers, with safe loaders only.

``load_marked(path)`` returns plain Python data (dicts, lists, scalars) in
which every dict and list is a :class:`MarkedDict` / :class:`MarkedList` that
remembers where each of its keys and items was written. Nothing in a file is
ever turned into a Python object other than these containers and scalars.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError, Diagnostic, Location

#: Refuse documents larger than this many nodes (guards against alias bombs).
MAX_NODES = 200_000
MAX_BYTES = 20_000_000
#: Refuse lists and mappings nested deeper than this (a hierarchy needs about ten).
MAX_DEPTH = 100


class MarkedDict(dict):
    """A dict that knows the file position of itself, its keys and values."""

    file: str = "<string>"
    mark: tuple[int, int] | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.key_marks: dict[Any, tuple[int, int] | None] = {}
        self.value_marks: dict[Any, tuple[int, int] | None] = {}
        #: Keys set by a ``--set`` option: their "position" is the option (loader.apply_overrides).
        self.override_labels: dict[Any, str] = {}
        #: Where everything inside is, when it came from a --set option rather than a file (the option).
        self.label: str | None = None
        #: Keys whose value is a scalar written over several lines (or as a | or > block): where each of
        #: its lines starts, as (offset in the value's text, line, column).
        self.multiline: dict[Any, list[tuple[int, int, int]]] = {}

    def where(self, key: Any = None, value: bool = False) -> Location:
        """Location of the dict, of one of its keys, or of a key's value."""
        label = self.override_labels.get(key, self.label)
        if label is not None:
            return Location(label)
        marks = self.value_marks if value else self.key_marks
        pos = marks.get(key, self.mark) if key is not None else self.mark
        return _loc(self.file, pos)


class MarkedList(list):
    """A list that knows the file position of itself and of each item."""

    file: str = "<string>"
    mark: tuple[int, int] | None = None

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.item_marks: list[tuple[int, int] | None] = []
        #: Where everything inside is, when it came from a --set option rather than a file (the option).
        self.label: str | None = None
        #: Items that are scalars written over several lines, as for MarkedDict.multiline.
        self.multiline: dict[int, list[tuple[int, int, int]]] = {}

    def where(self, index: int | None = None) -> Location:
        if self.label is not None:
            return Location(self.label)
        if index is not None and 0 <= index < len(self.item_marks):
            return _loc(self.file, self.item_marks[index])
        return _loc(self.file, self.mark)


def _loc(file: str, pos: tuple[int, int] | None) -> Location:
    if pos is None:
        return Location(file)
    return Location(file, pos[0], pos[1])


def where(container: Any, key: Any = None, value: bool = False) -> Location | None:
    """Location of ``container[key]`` if the container is marked, else None."""
    if isinstance(container, MarkedDict):
        return container.where(key, value)
    if isinstance(container, MarkedList):
        return container.where(key)
    return None


def _multiline(node: yaml.Node) -> bool:
    """A scalar whose text is not on its first line as written (a | or > block, or folded over lines)."""
    return isinstance(node, yaml.ScalarNode) and (
        node.style in ("|", ">") or node.start_mark.line != node.end_mark.line
    )


def _line_starts(node: yaml.Node) -> list[tuple[int, int, int]]:
    """Where each written line of a multi-line scalar starts: (offset in its text, line, column), 1-based.

    The text joins the lines, stripped of their indentation, with one character (a space when folded, a
    newline in a | block) between them, so an offset maps back to the line and column it was written at.
    """
    buffer = node.start_mark.buffer
    if not buffer:
        return []
    raw = buffer[node.start_mark.index : node.end_mark.index]
    line, col = node.start_mark.line + 1, node.start_mark.column + 1
    lines = raw.split("\n")
    starts, offset = [], 0
    if node.style in ("|", ">"):
        lines, line = lines[1:], line + 1  # the indicator line holds no text
        col = 1
    for i, text in enumerate(lines):
        stripped = text.lstrip() if (i or node.style in ("|", ">")) else text
        indent = len(text) - len(stripped)
        if stripped:
            starts.append((offset, line + i, (col if i == 0 and node.style not in ("|", ">") else 1) + indent))
            offset += len(stripped.rstrip()) + 1
    return starts


def one_line(container: Any, key: Any) -> bool:
    """Whether ``container[key]`` was written as a scalar on one line (its columns are then the text's)."""
    return isinstance(container, (MarkedDict, MarkedList)) and key not in container.multiline


def position_in(container: Any, key: Any, offset: int) -> tuple[int, int] | None:
    """The (line, column) of character ``offset`` of a multi-line scalar ``container[key]``, if known."""
    starts = container.multiline.get(key) if isinstance(container, (MarkedDict, MarkedList)) else None
    if not starts:
        return None
    first, line, col = max((s for s in starts if s[0] <= offset), default=starts[0])
    return line, col + offset - first


def _pos(node: yaml.Node) -> tuple[int, int]:
    # A quoted scalar's text starts one column after its opening quote.
    shift = 1 if isinstance(node, yaml.ScalarNode) and node.style in ("'", '"') else 0
    return (node.start_mark.line + 1, node.start_mark.column + 1 + shift)


_PLAIN_TAGS = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq", "tag:yaml.org,2002:omap")


def _too_deep(file: str, mark: yaml.Mark) -> ConfigError:
    return ConfigError(
        Diagnostic(
            _loc(file, (mark.line + 1, mark.column + 1)),
            f"invalid YAML: nesting too deep (more than {MAX_DEPTH} levels of lists and mappings)",
        )
    )


class _DepthLimitedLoader(yaml.SafeLoader):
    """The safe loader, refusing deep nesting with a position before Python's stack runs out."""

    def __init__(self, stream: Any, file: str) -> None:
        super().__init__(stream)
        self._file = file
        self._depth = 0

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node | None:
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _too_deep(self._file, self.peek_event().start_mark)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _construct(node: yaml.Node, file: str, loader: yaml.SafeLoader, budget: list[int], depth: int = 0) -> Any:
    budget[0] -= 1
    if budget[0] < 0:
        raise ConfigError(
            Diagnostic(
                _loc(file, _pos(node)), f"document too large (more than {MAX_NODES} nodes after expanding aliases)"
            )
        )
    if depth > MAX_DEPTH:
        # Only an alias that refers to its own ancestor gets here (composing limits written nesting).
        raise ConfigError(
            Diagnostic(
                _loc(file, _pos(node)), "invalid YAML: an alias refers to a node that contains it (a recursive alias)"
            )
        )
    if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)) and node.tag not in _PLAIN_TAGS:
        raise ConfigError(
            Diagnostic(
                _loc(file, _pos(node)),
                f"invalid YAML: unsupported tag '{node.tag}' (only plain mappings, lists and scalars are read)",
            )
        )
    if isinstance(node, yaml.MappingNode):
        loader.flatten_mapping(node)
        out = MarkedDict()
        out.file, out.mark = file, _pos(node)
        for key_node, value_node in node.value:
            key = _construct(key_node, file, loader, budget, depth + 1)
            if isinstance(key, (dict, list)):
                raise ConfigError(Diagnostic(_loc(file, _pos(key_node)), "a mapping key must be a plain value"))
            if key in out:
                raise ConfigError(Diagnostic(_loc(file, _pos(key_node)), f"duplicate key '{key}'"))
            out[key] = _construct(value_node, file, loader, budget, depth + 1)
            out.key_marks[key] = _pos(key_node)
            out.value_marks[key] = _pos(value_node)
            if _multiline(value_node):
                out.multiline[key] = _line_starts(value_node)
        return out
    if isinstance(node, yaml.SequenceNode):
        items = MarkedList()
        items.file, items.mark = file, _pos(node)
        for item in node.value:
            items.append(_construct(item, file, loader, budget, depth + 1))
            items.item_marks.append(_pos(item))
            if _multiline(item):
                items.multiline[len(items) - 1] = _line_starts(item)
        return items
    try:
        return loader.construct_object(node, deep=True)
    except (ValueError, OverflowError) as exc:
        # e.g. an integer of more than 4300 digits, or a date such as 2026-13-45
        text = str(node.value)
        shown = text if len(text) <= 40 else text[:37] + "..."
        raise ConfigError(
            Diagnostic(_loc(file, _pos(node)), f"cannot read the value '{shown}': {str(exc).split(';')[0]}")
        ) from None


def loads_marked(text: str, file: str = "<string>") -> Any:
    """Parse one YAML document from ``text`` keeping positions."""
    if len(text) > MAX_BYTES:
        raise ConfigError(Diagnostic(Location(file), f"file too large ({len(text)} bytes; at most {MAX_BYTES})"))
    try:
        loader = _DepthLimitedLoader(text, file)
    except yaml.reader.ReaderError as exc:
        raise _reader_error(exc, text, file) from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        return _construct(node, file, loader, [MAX_NODES])
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        loc = _loc(file, (mark.line + 1, mark.column + 1)) if mark else Location(file)
        problem = exc.problem or exc.context or "invalid YAML"
        raise ConfigError(Diagnostic(loc, f"invalid YAML: {problem}{_hint(problem)}")) from None
    except yaml.reader.ReaderError as exc:
        raise _reader_error(exc, text, file) from None
    except yaml.YAMLError as exc:
        raise ConfigError(Diagnostic(Location(file), f"invalid YAML: {exc}")) from None
    except RecursionError:
        raise ConfigError(Diagnostic(Location(file), "invalid YAML: nesting too deep")) from None
    finally:
        loader.dispose()


#: PyYAML's words for common slips, and what to do about them.
_HINTS = (
    ("found character '\\t'", "indent with spaces: YAML does not allow tabs"),
    (
        "mapping values are not allowed here",
        "a ':' followed by a space inside a value starts a mapping: quote the value",
    ),
    ("expected ',' or ']'", "a list opened with '[' is not closed (or a ',' is missing)"),
    ("expected ',' or '}'", "a mapping opened with '{' is not closed (or a ',' is missing)"),
    ("found undefined alias", "an alias *name needs an anchor &name above it"),
    ("could not find expected ':'", "a key needs ': value' after it (or quote a text that holds a ':')"),
    ("did not find expected key", "the indentation does not line up with the keys above it"),
    ("found unexpected end of stream", "a quote or bracket is not closed"),
    ("did not find expected '-' indicator", "the items of a list start with '- ' at the same indentation"),
)


def _hint(problem: str) -> str:
    for words, hint in _HINTS:
        if words in problem:
            return f" (hint: {hint})"
    return ""


def _reader_error(exc: yaml.reader.ReaderError, text: str, file: str) -> ConfigError:
    """A control character in the text: say which, and where."""
    pos = exc.position
    line = text.count("\n", 0, pos) + 1
    column = pos - (text.rfind("\n", 0, pos) + 1) + 1
    char = exc.character if isinstance(exc.character, str) else chr(exc.character)
    return ConfigError(
        Diagnostic(
            Location(file, line, column),
            f"invalid YAML: the control character {char.encode('unicode_escape').decode()} is not allowed",
        )
    )


def load_marked(path: str | os.PathLike) -> Any:
    """Read and parse a YAML file keeping positions; errors name the file."""
    path = Path(path)
    name = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(Diagnostic(Location(name), "file not found")) from None
    except IsADirectoryError:
        raise ConfigError(Diagnostic(Location(name), "is a directory, expected a YAML file")) from None
    except OSError as exc:
        raise ConfigError(Diagnostic(Location(name), f"cannot read file: {exc.strerror}")) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            Diagnostic(Location(name), f"not a UTF-8 text file (bad byte at offset {exc.start})")
        ) from None
    if "\x00" in text:
        raise ConfigError(Diagnostic(Location(name), "not a text file (contains NUL bytes)"))
    return loads_marked(text, name)


def to_plain(data: Any) -> Any:
    """Strip marks: MarkedDict/MarkedList become dict/list (for dumping)."""
    if isinstance(data, dict):
        return {k: to_plain(v) for k, v in data.items()}
    if isinstance(data, list):
        return [to_plain(v) for v in data]
    return data


def dump(data: Any) -> str:
    """Dump plain data as block-style YAML with keys in insertion order."""
    return yaml.safe_dump(to_plain(data), sort_keys=False, default_flow_style=False)
