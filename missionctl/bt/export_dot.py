"""Graphviz export of a behaviour tree, in the usual notation, and rendering through ``dot``.

Fallbacks are boxes labelled ``?``, Sequences boxes labelled ``→`` (their names are the
tooltips), Conditions ellipses and Actions rounded boxes. ``ordering=out`` keeps children left
to right in priority order. A subtree that synthesis shares (a condition needed by several
actions) is drawn once, with an edge from every place that needs it, so that the drawing stays
linear in the library where the tree is exponentially larger; the tree that runs is the drawing
unfolded from the root.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from missionctl.bt.tree import Interned, Node
from missionctl.errors import SynthesisError
from missionctl.files import write_atomic

__all__ = ["dot_available", "render", "to_dot"]

_STYLE = {
    "Fallback": 'label="?", shape=square, style=filled, fillcolor="#f2f2f2", fontsize=20',
    "Sequence": 'label="→", shape=square, style=filled, fillcolor="#f2f2f2", fontsize=20',
    "Condition": 'shape=ellipse, style=filled, fillcolor="#fff4c2"',
    "Action": 'shape=box, style="rounded,filled", fillcolor="#cfe8ff"',
}


def _quote(text: str) -> str:
    """A DOT double-quoted string (escaping backslashes, quotes and newlines)."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{escaped}"'


def to_dot(node: Node, *, title: str | None = None) -> str:
    """The tree as a Graphviz ``digraph``; ``title`` names the graph (default: the root name)."""
    lines = [
        f"digraph {_quote(title if title is not None else node.name)} {{",
        "  graph [ordering=out, rankdir=TB, nodesep=0.3];",
        '  node [fontname="Helvetica"];',
        "  edge [arrowhead=none];",
    ]
    interned = Interned([node])
    shared = interned.shared(interned.occurrences(node))
    drawn: dict[int, str] = {}  # number of a shared subtree -> its DOT node
    counter = 0
    stack: list[tuple[Node, str | None]] = [(node, None)]
    while stack:
        current, parent = stack.pop()
        number = interned.number(current)
        if number in drawn:
            lines.append(f"  {parent} -> {drawn[number]};")
            continue
        ident = f"n{counter}"
        counter += 1
        if number in shared:
            drawn[number] = ident
        if current.type in ("Fallback", "Sequence"):
            attrs = f"{_STYLE[current.type]}, tooltip={_quote(f'{current.type}: {current.name}')}"
        else:
            attrs = f"label={_quote(current.name)}, {_STYLE[current.type]}"
        lines.append(f"  {ident} [{attrs}];")
        if parent is not None:
            lines.append(f"  {parent} -> {ident};")
        stack.extend((child, ident) for child in reversed(current.children))
    lines.append("}")
    return "\n".join(lines) + "\n"


def dot_available() -> bool:
    """Whether Graphviz ``dot`` is on the PATH."""
    return shutil.which("dot") is not None


def render(dot_text: str, path: Path, fmt: str = "svg") -> Path:
    """Render DOT text to ``path`` with Graphviz (``fmt`` is a ``dot -T`` format: svg, png, ...).

    Raises :class:`SynthesisError` when ``dot`` is missing or rejects the input.
    """
    exe = shutil.which("dot")
    if exe is None:
        raise SynthesisError("Graphviz 'dot' is not on the PATH; install graphviz to render trees")
    # dot writes to stdout; the file is written atomically like every other.
    result = subprocess.run(
        [exe, f"-T{fmt}"], input=dot_text.encode("utf-8"), capture_output=True, check=False
    )
    if result.returncode != 0:
        message = result.stderr.decode("utf-8", "replace").strip()
        raise SynthesisError(f"{path}: dot -T{fmt} failed: {message}")
    try:
        write_atomic(path, result.stdout)
    except OSError as exc:
        raise SynthesisError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path
