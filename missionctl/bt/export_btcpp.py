"""BehaviorTree.CPP v4 XML export, loadable by BT.CPP's ``createTreeFromText`` and by Groot2.

Fallbacks become ``ReactiveFallback`` and Sequences ``ReactiveSequence``: like the memoryless
py_trees composites of :mod:`missionctl.bt.runtime`, they re-check earlier children on every
tick. Leaves use the explicit ``<Action ID=...>`` / ``<Condition ID=...>`` form, with an ID in
CamelCase derived from the name (``Set flight mode OFFBOARD`` -> ``SetFlightModeOffboard``) and
the human name in the ``name`` attribute. ``<TreeNodesModel>`` lists every leaf ID, so that
Groot2 opens the file without unknown-node errors.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping

from missionctl.bt.tree import Node

__all__ = ["IdAllocator", "to_btcpp", "xml_id", "xml_text"]

_COMPOSITE_TAG = {"Fallback": "ReactiveFallback", "Sequence": "ReactiveSequence"}
# Characters XML 1.0 cannot carry at all, even escaped (control characters, lone surrogates).
_NOT_XML = re.compile("[^\t\n\r\x20-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_text(text: str) -> str:
    """``text`` with every character XML 1.0 cannot represent replaced by U+FFFD."""
    return _NOT_XML.sub("\ufffd", text)


def xml_id(name: str) -> str:
    """A valid XML name in CamelCase derived from ``name`` (ASCII letters and digits only).

    >>> xml_id("Set flight mode OFFBOARD")
    'SetFlightModeOffboard'
    >>> xml_id("2nd pass")
    'N2ndPass'
    """
    words = re.findall(r"[A-Za-z0-9]+", name)
    ident = "".join(w[:1].upper() + w[1:].lower() for w in words) or "Node"
    # An XML name cannot start with a digit; "xml" prefixes are reserved.
    if ident[0].isdigit() or ident.lower().startswith("xml"):
        ident = "N" + ident
    return ident


class IdAllocator:
    """Gives each (kind, name) one ID, unique across kinds: a clash gets a numeric suffix."""

    def __init__(self, reserved: tuple[str, ...] = ()) -> None:
        self._ids: dict[tuple[str, str], str] = {}
        self._taken: set[str] = set(reserved)

    def __call__(self, kind: str, name: str) -> str:
        key = (kind, name)
        if key not in self._ids:
            base = xml_id(name)
            ident, n = base, 2
            while ident in self._taken:
                ident, n = f"{base}{n}", n + 1
            self._taken.add(ident)
            self._ids[key] = ident
        return self._ids[key]

    @property
    def models(self) -> list[tuple[str, str]]:
        """(kind, ID) of every leaf ID given out: Actions, then Conditions, in first-use order."""
        pairs = [(kind, ident) for (kind, _), ident in self._ids.items()]
        return sorted(pairs, key=lambda p: p[0] != "Action")


_XML_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")


def _check_id(tree_id: str) -> None:
    if not _XML_NAME.fullmatch(tree_id):
        raise ValueError(f"tree ID {tree_id!r} is not a valid XML name")


def to_btcpp(
    node: Node, *, tree_id: str = "MainTree", subtrees: Mapping[str, Node] | None = None
) -> str:
    """The tree as a BT.CPP v4 document: ``<BehaviorTree ID=tree_id>``, the main tree to execute.

    ``subtrees`` maps further tree IDs to subtrees of ``node`` (the same objects, by identity):
    each is written as its own ``<BehaviorTree>`` and referenced as ``<SubTree ID=.../>`` where it
    occurs, as the root tree does with its task and default trees. Tree IDs must be valid XML
    names; leaf IDs never clash with them.
    """
    subtrees = dict(subtrees or {})
    for ident in (tree_id, *subtrees):
        _check_id(ident)
    by_identity = {id(sub): ident for ident, sub in subtrees.items()}
    ids = IdAllocator(reserved=(tree_id, *subtrees))
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree_id})
    for ident, top in ((tree_id, node), *subtrees.items()):
        tree = ET.SubElement(root, "BehaviorTree", {"ID": ident})
        _emit(top, tree, ids, {k: v for k, v in by_identity.items() if v != ident})
    model = ET.SubElement(root, "TreeNodesModel")
    for kind, ident in ids.models:
        ET.SubElement(model, kind, {"ID": ident})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def _emit(node: Node, tree: ET.Element, ids: IdAllocator, refs: dict[int, str]) -> None:
    """Append ``node`` under ``tree``; nodes in ``refs`` (by identity) become SubTree references."""
    stack: list[tuple[Node, ET.Element]] = [(node, tree)]
    while stack:
        current, parent = stack.pop()
        if id(current) in refs:
            ET.SubElement(parent, "SubTree", {"ID": refs[id(current)]})
        elif current.type in _COMPOSITE_TAG:
            tag = _COMPOSITE_TAG[current.type]
            element = ET.SubElement(parent, tag, {"name": xml_text(current.name)})
            # Pushed in reverse so that siblings are popped, and appended, in priority order.
            stack.extend((child, element) for child in reversed(current.children))
        else:
            ET.SubElement(
                parent,
                current.type,
                {"ID": ids(current.type, current.name), "name": xml_text(current.name)},
            )
