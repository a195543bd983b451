"""YAML loading that keeps the line and column of every node.

PyYAML's composer gives each node a start mark; we walk the node tree once, alongside the
constructed data, and record the mark of every value and every mapping key by its field path.
Errors found later (schema, cross-references) then point at the exact node a user wrote.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from missionctl.errors import InputFileError, Location, SpecError
from missionctl.files import read_input

__all__ = [
    "MAX_DOCUMENT_BYTES",
    "MAX_DOCUMENT_DEPTH",
    "MAX_DOCUMENT_NODES",
    "Document",
    "FieldPath",
    "format_path",
    "load_document",
    "load_yaml",
]

FieldPath = tuple[str | int, ...]


def format_path(path: FieldPath) -> str:
    """Render a field path the way users write it: ``agents[0].start_m[2]``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


@dataclass(frozen=True)
class Document:
    """A loaded YAML document: its data, its file, and the marks of its nodes.

    ``failed`` names the parts that failed the schema: a top-level field ``("map",)`` or an item
    of a top-level list ``("agents", 2)``. Cross-reference checks read the document through
    :meth:`items` and :meth:`section`, which skip those parts, so that one ``validate`` run
    reports the schema problems and the cross-reference problems of everything else.
    """

    path: Path
    data: Any
    value_marks: dict[FieldPath, tuple[int, int]] = field(repr=False)
    key_marks: dict[FieldPath, tuple[int, int]] = field(repr=False)
    failed: frozenset[FieldPath] = frozenset()

    @property
    def display(self) -> str:
        return str(self.path)

    def location(self, path: FieldPath, *, key: bool = False) -> Location:
        """The location of a node, or of the nearest enclosing node that has one.

        With ``key=True`` it points at the mapping key rather than the value (for unknown fields).
        """
        marks = self.key_marks if key else self.value_marks
        probe = tuple(path)
        while probe:
            if probe in marks:
                line, col = marks[probe]
                return Location(self.display, line, col, format_path(path))
            if key:
                marks = self.value_marks
                key = False
                continue
            probe = probe[:-1]
        line, col = self.value_marks.get((), (1, 1))
        return Location(self.display, line, col, format_path(path))

    def error(self, path: FieldPath, message: str, *, key: bool = False) -> SpecError:
        return SpecError.at(self.location(path, key=key), message)

    def with_failures(self, paths: Iterable[FieldPath]) -> Document:
        """This document with the parts holding the schema errors at ``paths`` marked failed.

        A problem anywhere inside an item of a top-level list fails that item alone; one inside
        any other top-level field fails the field. A problem at the top level itself (a missing
        or unknown top-level field) fails nothing: there is no part to leave out.
        """
        parts: set[FieldPath] = set()
        for path in paths:
            if not path:
                continue
            key = path[0]
            if len(path) > 1 and isinstance(path[1], int) and isinstance(self.data.get(key), list):
                parts.add((key, path[1]))
            else:
                parts.add((key,))
        return replace(self, failed=frozenset(parts))

    def section(self, key: str, default: Any = None) -> Any:
        """The top-level field ``key`` if it is present and passed the schema, else ``default``."""
        if (key,) in self.failed or key not in self.data:
            return default
        return self.data[key]

    def items(self, key: str) -> list[tuple[int, Any]]:
        """``(index, item)`` for the items of the top-level list ``key`` that passed the schema."""
        value = self.section(key, [])
        if not isinstance(value, list):
            return []
        return [(i, item) for i, item in enumerate(value) if (key, i) not in self.failed]

    def complete(self, key: str) -> bool:
        """Whether every part of the top-level field ``key`` passed the schema.

        A check that concludes "no agent has ..." needs every agent, not only the ones that passed.
        """
        return not any(part[0] == key for part in self.failed)


#: A document larger than this is refused before it is parsed (a 10,000-task mission is about
#: 0.6 MiB; pure-Python YAML takes about 0.3 GB and many seconds per MiB).
MAX_DOCUMENT_BYTES = 4 * 2**20
#: Values (scalars, lists, mappings, keys) in a document, counting each alias as a copy of what
#: it names: a 400-byte "billion laughs" of nested aliases would otherwise expand to gigabytes
#: in the checks that walk the data.
MAX_DOCUMENT_NODES = 1_000_000
#: Nesting of a document, aliases expanded (the schemas need 6).
MAX_DOCUMENT_DEPTH = 64


#: A lone UTF-16 surrogate, which YAML's "\uXXXX" escapes can write.
_SURROGATE = re.compile("[\ud800-\udfff]")


class _Composer(yaml.SafeLoader):
    """PyYAML's safe loader, counting values and depth as if every alias were a copy.

    Anchors and aliases stay allowed (``<<: *defaults`` is how users share agent settings), but
    each alias costs the size of what it names, so the whole document is refused, at the
    alias, once the expanded size passes :data:`MAX_DOCUMENT_NODES`. An alias inside its own
    anchor (``self: &s [*s]``), which would expand forever, is refused where it is written.
    """

    def __init__(self, text: str, shown: str) -> None:
        super().__init__(text)
        self._shown = shown
        self._nodes = 0
        self._depth = 0
        # Expanded size of each anchored node, expanded height of every node (by id: the
        # composed nodes live as long as the loader), and the anchors being composed.
        self._sizes: dict[int, int] = {}
        self._heights: dict[int, int] = {}
        self._open: dict[str, int] = {}

    def _error(self, mark: Any, message: str) -> SpecError:
        return SpecError.at(Location(self._shown, mark.line + 1, mark.column + 1), message)

    def _count(self, size: int, height: int, mark: Any) -> None:
        self._nodes += size
        if self._nodes > MAX_DOCUMENT_NODES:
            raise self._error(
                mark,
                f"document too large: more than {MAX_DOCUMENT_NODES:,} values with its "
                "aliases expanded",
            )
        if self._depth + height > MAX_DOCUMENT_DEPTH:
            raise self._error(mark, f"invalid YAML: nested deeper than {MAX_DOCUMENT_DEPTH} levels")

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            anchor = event.anchor
            if anchor in self._open:
                raise self._error(
                    event.start_mark,
                    f"alias '*{anchor}' is inside the value of its own anchor '&{anchor}' "
                    f"(line {self._open[anchor]}), which would repeat forever",
                )
            node = super().compose_node(parent, index)  # PyYAML refuses an undefined alias
            assert node is not None
            self._count(self._sizes[id(node)], self._heights[id(node)], event.start_mark)
            return node
        anchor = getattr(event, "anchor", None)
        outer = self._open.get(anchor) if anchor is not None else None
        before = self._nodes
        self._count(1, 1, event.start_mark)
        if anchor is not None:
            self._open[anchor] = event.start_mark.line + 1
        self._depth += 1
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        assert node is not None
        if isinstance(node, yaml.ScalarNode) and (half := _SURROGATE.search(node.value)):
            # "\udc80" in a double-quoted scalar is half of a UTF-16 pair, no character: no
            # file, terminal or font can take it (matplotlib raised a TypeError on a title).
            raise self._error(
                event.start_mark,
                f"not text: '\\u{ord(half.group()):04x}' is half of a UTF-16 surrogate pair, "
                "not a character",
            )
        children: list[yaml.Node] = []
        if isinstance(node, yaml.MappingNode):
            children = [part for pair in node.value for part in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = node.value
        self._heights[id(node)] = 1 + max((self._heights[id(c)] for c in children), default=0)
        if anchor is not None:
            del self._open[anchor]
            if outer is not None:  # the same anchor name, redefined inside its own value
                self._open[anchor] = outer
            self._sizes[id(node)] = self._nodes - before
        return node


def _record(
    root: yaml.Node,
    values: dict[FieldPath, tuple[int, int]],
    keys: dict[FieldPath, tuple[int, int]],
    doc: Path,
) -> None:
    """Record the mark of every value and key by field path, in document order.

    Iterative: an alias is walked as the copy it stands for, so the walk can be deeper than
    the text (the composer has already bounded its size and depth).
    """
    stack: list[tuple[yaml.Node, FieldPath]] = [(root, ())]
    while stack:
        node, path = stack.pop()
        values[path] = (node.start_mark.line + 1, node.start_mark.column + 1)
        if isinstance(node, yaml.MappingNode):
            seen: dict[str, int] = {}
            children: list[tuple[yaml.Node, FieldPath]] = []
            for key_node, value_node in node.value:
                key = (
                    str(key_node.value) if isinstance(key_node, yaml.ScalarNode) else repr(key_node)
                )
                line = key_node.start_mark.line + 1
                if key in seen:
                    # PyYAML silently keeps the last of two equal keys; a user who typed a key
                    # twice almost certainly lost one of the values, so we refuse it.
                    where = Location(
                        str(doc), line, key_node.start_mark.column + 1, format_path(path)
                    )
                    raise SpecError.at(
                        where, f"duplicate key '{key}' (first defined at line {seen[key]})"
                    )
                seen[key] = line
                keys[(*path, key)] = (line, key_node.start_mark.column + 1)
                children.append((value_node, (*path, key)))
            stack.extend(reversed(children))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((item, (*path, i)) for i, item in reversed(list(enumerate(node.value))))


def _parse(path: Path) -> tuple[yaml.Node | None, Any]:
    """The composed node graph and the data of the YAML file ``path``, under the limits above.

    The file must be a regular file of at most :data:`MAX_DOCUMENT_BYTES`; pipes and devices
    are refused before they are opened (see :mod:`missionctl.files`).
    """
    shown = str(path)
    try:
        raw = read_input(path, max_bytes=MAX_DOCUMENT_BYTES)
    except InputFileError as exc:
        raise SpecError.at(Location(shown, 1, 1), exc.reason) from None
    if b"\x00" in raw:
        raise SpecError.at(Location(shown, 1, 1), "not a text file (binary content)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise SpecError.at(Location(shown, line, 1), "not a text file (not valid UTF-8)") from None
    loader: _Composer | None = None
    try:
        loader = _Composer(text, shown)
        node = loader.get_single_node()
        return node, loader.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        problem = exc.problem or exc.context or "syntax error"
        raise SpecError.at(Location(shown, line, col), f"invalid YAML: {problem}") from None
    except yaml.reader.ReaderError as exc:
        line = text[: exc.position].count("\n") + 1
        raise SpecError.at(
            Location(shown, line, 1),
            f"not a text file (control character #x{exc.character:04x})",
        ) from None
    except yaml.YAMLError as exc:
        raise SpecError.at(Location(shown, 1, 1), f"invalid YAML: {exc}") from None
    except RecursionError:
        raise SpecError.at(Location(shown, 1, 1), "invalid YAML: nested too deeply") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml(path: Path) -> Any:
    """The data of a YAML file that is not a missionctl document (a fault file), read and
    parsed under the same limits as documents. Raises :class:`SpecError`."""
    return _parse(path)[1]


def load_document(path: Path) -> Document:
    """Load one YAML file, keeping marks. Every failure is a one-line :class:`SpecError`."""
    shown = str(path)
    node, data = _parse(path)
    if node is None:
        raise SpecError.at(
            Location(shown, 1, 1), "empty document; expected a mapping with a 'kind' field"
        )
    values: dict[FieldPath, tuple[int, int]] = {}
    keys: dict[FieldPath, tuple[int, int]] = {}
    _record(node, values, keys, path)
    if not isinstance(data, dict):
        kind = type(data).__name__ if data is not None else "null"
        names = {"list": "a list", "str": "a string", "int": "a number", "float": "a number"}
        line, col = values[()]
        raise SpecError.at(
            Location(shown, line, col),
            f"top level must be a mapping with a 'kind' field, not {names.get(kind, kind)}",
        )
    return Document(path=path, data=data, value_marks=values, key_marks=keys)
