"""BehaviorTree.CPP v4 XML export that every 4.x release loads (and Groot2 opens).

Fallbacks become ``ReactiveFallback`` and Sequences ``ReactiveSequence``: like the memoryless
py_trees composites of :mod:`missionctl.bt.runtime`, they re-check earlier children on every
tick. Leaves use the short form, ``<FollowPath name="Follow path"/>``: releases 4.7 to 4.10 look
up a ReactiveSequence's children by element name, so the long form ``<Action ID=.../>`` fails
there with "Unknown node type: Action". The ID is the CamelCase of the name, never one that
BT.CPP reserves (see :mod:`missionctl.bt.btcpp_names`); the human name is the ``name``
attribute. ``<TreeNodesModel>`` lists every leaf ID as ``<Action ID=.../>`` or
``<Condition ID=.../>``, so that Groot2 opens the file without unknown-node errors.

A subtree that synthesis shares (a condition needed by several actions) is written once, as a
``<BehaviorTree>`` referenced by ``<SubTree ID=.../>`` wherever it occurs: the file stays linear
in the library even where the tree it denotes is exponentially larger. XML nesting stays within
:data:`MAX_XML_DEPTH` levels: BT.CPP up to 4.7 bundles a tinyxml2 that refuses 100, and 4.10
refuses 256. A deeper tree is cut into more parts, one per expanded condition (a Fallback)
where needed. Parts are found by structure, so equal subtrees of the task and default trees are
one part.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from collections import deque
from collections.abc import Mapping

from missionctl.bt.btcpp_names import IdAllocator, check_tree_id, xml_id
from missionctl.bt.tree import Interned, Node

__all__ = ["MAX_XML_DEPTH", "to_btcpp", "xml_id", "xml_text"]

#: Deepest element of a written document, counting ``<root>`` as level 1.
MAX_XML_DEPTH = 64
# Levels above a tree's top node: <root> and <BehaviorTree>.
_ABOVE_TOP = 2
_COMPOSITE_TAG = {"Fallback": "ReactiveFallback", "Sequence": "ReactiveSequence"}
# Characters XML 1.0 cannot carry at all, even escaped (control characters, lone surrogates),
# and DEL, which BT.CPP 4.10 refuses in instance names.
_NOT_XML = re.compile("[^\t\n\r\x20-\x7e\x80-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def xml_text(text: str) -> str:
    """``text`` with every character XML 1.0 (or BT.CPP) cannot carry replaced by U+FFFD."""
    return _NOT_XML.sub("\ufffd", text)


def _parts(interned: Interned, fixed: set[int]) -> set[int]:
    """Structures to write as parts of their own so that no part nests too deep.

    Bottom-up, a node's height counts its descendants down to a leaf or to a part (which is
    one ``<SubTree/>`` element). A Fallback two levels before the limit becomes a part:
    synthesized trees have a Fallback at least every second level, so they are cut at
    expanded conditions only; any composite at the limit itself is cut, for other trees.
    """
    limit = MAX_XML_DEPTH - _ABOVE_TOP - 1  # the height of a top node at the deepest level
    height: dict[int, int] = {}
    parts: set[int] = set()
    for node in interned.order:
        number = interned.number(node)
        if not node.children:
            height[number] = 0
            continue
        below = (interned.number(c) for c in node.children)
        height[number] = 1 + max(0 if c in parts or c in fixed else height[c] for c in below)
        if height[number] >= (limit - 2 if node.type == "Fallback" else limit):
            parts.add(number)
    return parts


def to_btcpp(
    node: Node, *, tree_id: str = "MainTree", subtrees: Mapping[str, Node] | None = None
) -> str:
    """The tree as a BT.CPP v4 document: ``<BehaviorTree ID=tree_id>``, the main tree to execute.

    ``subtrees`` maps further tree IDs to subtrees of ``node``: each is written as its own
    ``<BehaviorTree>`` and referenced as ``<SubTree ID=.../>`` wherever it occurs, as the root
    tree does with its task and default trees. Parts cut for depth get the ID of their
    condition with ``Tree`` appended (``IsFlyingTree``). Tree IDs must match
    :data:`~missionctl.bt.btcpp_names.ID_PATTERN` and not be reserved (``ValueError``); leaf
    IDs never clash with them.
    """
    subtrees = dict(subtrees or {})
    if tree_id in subtrees:
        raise ValueError(f"tree ID {tree_id!r} names both the main tree and a subtree")
    for ident in (tree_id, *subtrees):
        check_tree_id(ident)
    interned = Interned([node, *subtrees.values()])
    refs = {interned.number(sub): ident for ident, sub in subtrees.items()}
    shared = interned.shared(interned.occurrences(node))
    parts = _parts(interned, set(refs) | shared) | shared
    ids = IdAllocator(taken=(tree_id, *subtrees))
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree_id})
    queue: deque[tuple[str, Node]] = deque([(tree_id, node), *subtrees.items()])
    while queue:
        ident, top = queue.popleft()
        stack = [(top, ET.SubElement(root, "BehaviorTree", {"ID": ident}))]
        while stack:
            current, parent = stack.pop()
            number = interned.number(current)
            if current is not top and (number in refs or number in parts):
                if number not in refs:
                    refs[number] = ids.fresh(xml_id(current.name) + "Tree")
                    queue.append((refs[number], current))
                ET.SubElement(parent, "SubTree", {"ID": refs[number]})
            elif current.type in _COMPOSITE_TAG:
                tag = _COMPOSITE_TAG[current.type]
                element = ET.SubElement(parent, tag, {"name": xml_text(current.name)})
                # Pushed in reverse so that siblings are popped, and appended, in priority order.
                stack.extend((child, element) for child in reversed(current.children))
            else:
                leaf_id = ids(current.type, current.name)
                ET.SubElement(parent, leaf_id, {"name": xml_text(current.name)})
    model = ET.SubElement(root, "TreeNodesModel")
    for kind, ident in ids.models():
        ET.SubElement(model, kind, {"ID": ident})
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
