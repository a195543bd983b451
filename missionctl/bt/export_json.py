"""JSON export of a behaviour tree: ``{"type", "name", "children"}`` per node, nothing else.

The shape is a public contract (``missionctl synth --format json``), so primitives are not part
of it: :func:`from_dict` recovers them from a capability library, or from the default
snake_case rule.
"""

from __future__ import annotations

import json
from typing import Any

from missionctl.bt.tree import Node, NodeType, library_primitive
from missionctl.errors import SynthesisError
from missionctl.spec.model import CapabilityLibrary

__all__ = ["from_dict", "to_dict", "to_json"]

_TYPES: tuple[NodeType, ...] = ("Fallback", "Sequence", "Condition", "Action")


def to_dict(node: Node) -> dict[str, Any]:
    """The tree as nested dicts: ``{"type": ..., "name": ..., "children": [...]}``.

    Iterative, so that a tree hundreds of conditions deep does not hit the recursion limit.
    """
    top: dict[str, Any] = {"type": node.type, "name": node.name, "children": []}
    stack: list[tuple[Node, list[dict[str, Any]]]] = [(node, top["children"])]
    while stack:
        current, children = stack.pop()
        for child in current.children:
            entry: dict[str, Any] = {"type": child.type, "name": child.name, "children": []}
            children.append(entry)
            stack.append((child, entry["children"]))
    return top


def to_json(node: Node, *, indent: int | None = 2) -> str:
    """The tree as one JSON document (see :func:`to_dict`), as ``json.dumps`` would write it.

    Written without recursion: ``json.dumps`` refuses documents nested about 500 deep, which a
    chain of 250 preconditions reaches.
    """

    def newline(level: int) -> str:
        return "" if indent is None else "\n" + " " * (indent * level)

    sep = ", " if indent is None else ","
    parts: list[str] = []
    stack: list[str | tuple[Node, int]] = [(node, 0)]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            parts.append(item)
            continue
        current, level = item
        inner = newline(level + 1)
        parts.append(
            f'{{{inner}"type": {_string(current.type)}{sep}{inner}"name": '
            f'{_string(current.name)}{sep}{inner}"children": ['
        )
        if not current.children:
            parts.append(f"]{newline(level)}}}")
            continue
        stack.append(f"{inner}]{newline(level)}}}")
        for i in range(len(current.children) - 1, -1, -1):
            stack.append((current.children[i], level + 2))
            stack.append(("" if i == 0 else sep) + newline(level + 2))
    return "".join(parts)


def _string(text: str) -> str:
    return json.dumps(text, ensure_ascii=False)


def from_dict(data: Any, library: CapabilityLibrary | None = None, *, path: str = "$") -> Node:
    """The tree of a :func:`to_dict` document.

    Leaf primitives come from ``library`` when given (an action's ``primitive``, a condition's
    declared primitive), else from the snake_case of the name. Raises :class:`SynthesisError`
    naming the JSON path of a malformed node.
    """
    # Post-order without recursion: a node is built once its children are.
    built: dict[int, Node] = {}
    stack: list[tuple[Any, str, bool]] = [(data, path, False)]
    while stack:
        item, where, ready = stack.pop()
        if not ready:
            children = _checked(item, where)
            stack.append((item, where, True))
            stack.extend(
                (child, f"{where}.children[{i}]", False) for i, child in enumerate(children)
            )
            continue
        kind, name = item["type"], item["name"]
        if kind in ("Condition", "Action"):
            primitive = "" if library is None else library_primitive(kind, name, library)
            built[id(item)] = Node(kind, name, (), primitive)
        else:
            built[id(item)] = Node(kind, name, tuple(built[id(c)] for c in item["children"]))
    return built[id(data)]


def _checked(data: Any, path: str) -> list[Any]:
    """The children of one node of a :func:`to_dict` document, once its shape is checked."""
    if not isinstance(data, dict) or set(data) != {"type", "name", "children"}:
        raise SynthesisError(f"{path}: a node must be an object with keys type, name, children")
    kind, name, children = data["type"], data["name"], data["children"]
    if kind not in _TYPES:
        raise SynthesisError(f"{path}.type: unknown node type {kind!r}")
    if not isinstance(name, str) or not isinstance(children, list):
        raise SynthesisError(f"{path}: 'name' must be a string and 'children' a list")
    if kind in ("Condition", "Action"):
        if children:
            raise SynthesisError(f"{path}.children: a {kind} has no children")
    elif not children:
        raise SynthesisError(f"{path}.children: a {kind} needs at least one child")
    return children
