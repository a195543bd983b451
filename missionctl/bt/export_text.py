"""Text export of a behaviour tree: an indented tree in behaviour-tree notation.

``? name`` is a Fallback, ``→ name`` a Sequence, ``(name)`` a Condition and ``[name]`` an Action::

    ? At goal point
    ├── (At goal point)
    └── → Follow path
        ├── ? Has path
        ...
"""

from __future__ import annotations

from missionctl.bt.tree import Node

__all__ = ["label", "to_text"]


def label(node: Node) -> str:
    """The one-line label of a node in the text notation."""
    if node.type == "Fallback":
        return f"? {node.name}"
    if node.type == "Sequence":
        return f"→ {node.name}"
    if node.type == "Condition":
        return f"({node.name})"
    return f"[{node.name}]"


def to_text(node: Node) -> str:
    """The tree as indented lines with box-drawing connectors, ending in a newline."""
    lines = [label(node)]
    stack: list[tuple[Node, str, bool]] = [
        (child, "", i == len(node.children) - 1) for i, child in enumerate(node.children)
    ][::-1]
    while stack:
        current, prefix, last = stack.pop()
        lines.append(prefix + ("└── " if last else "├── ") + label(current))
        child_prefix = prefix + ("    " if last else "│   ")
        n = len(current.children)
        stack.extend((current.children[i], child_prefix, i == n - 1) for i in range(n - 1, -1, -1))
    return "\n".join(lines) + "\n"
