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
    """The tree as nested dicts: ``{"type": ..., "name": ..., "children": [...]}``."""
    return {
        "type": node.type,
        "name": node.name,
        "children": [to_dict(child) for child in node.children],
    }


def to_json(node: Node, *, indent: int | None = 2) -> str:
    """The tree as one JSON document (see :func:`to_dict`)."""
    return json.dumps(to_dict(node), indent=indent, ensure_ascii=False)


def from_dict(data: Any, library: CapabilityLibrary | None = None, *, path: str = "$") -> Node:
    """The tree of a :func:`to_dict` document.

    Leaf primitives come from ``library`` when given (an action's ``primitive``, a condition's
    declared primitive), else from the snake_case of the name. Raises :class:`SynthesisError`
    naming the JSON path of a malformed node.
    """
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
        primitive = "" if library is None else library_primitive(kind, name, library)
        return Node(kind, name, (), primitive)
    if not children:
        raise SynthesisError(f"{path}.children: a {kind} needs at least one child")
    return Node(
        kind,
        name,
        tuple(
            from_dict(child, library, path=f"{path}.children[{i}]")
            for i, child in enumerate(children)
        ),
    )
