"""Hypothesis strategies shared by the tree tests."""

from __future__ import annotations

from hypothesis import strategies as st

from missionctl.bt import Node

#: Any text that XML or BT.CPP might choke on, lone surrogates aside (they cannot be UTF-8).
any_names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=12)


def trees(
    names: st.SearchStrategy[str], *, max_children: int, max_leaves: int
) -> st.SearchStrategy[Node]:
    """Trees of Fallbacks and Sequences over Condition and Action leaves named from ``names``."""
    leaves = st.builds(Node.condition, names) | st.builds(Node.action, names)
    return st.recursive(
        leaves,
        lambda kids: st.builds(
            lambda kind, name, children: Node(kind, name, tuple(children)),
            st.sampled_from(["Fallback", "Sequence"]),
            names,
            st.lists(kids, min_size=1, max_size=max_children),
        ),
        max_leaves=max_leaves,
    )
