"""What a BehaviorTree.CPP document must satisfy beyond what the bundled 4.8.2 checks.

Written from BT.CPP's sources, not from our exporter: 4.8.4 and later refuse ``Root`` as a tree
or node ID; 4.10 refuses ``.`` (and spaces, ``:``, ...) in model names and DEL in instance names;
tinyxml2 up to BT.CPP 4.7 refuses elements nested 100 deep, and 4.10 refuses 256; a leaf whose
ID is a built-in binds the built-in. behaviortreepy's 4.8.2 catches none of these, so they are
checked here on the text.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from missionctl.bt.btcpp_names import BUILTIN_NODE_IDS

#: Depth tinyxml2 (BT.CPP <= 4.7) refuses, counting <root> as 1.
TINYXML2_DEPTH = 100
MODEL_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
COMPOSITES = {"ReactiveFallback": "Fallback", "ReactiveSequence": "Sequence"}
STRUCTURE = {"Action", "Condition", "Control", "Decorator", "BehaviorTree", "TreeNodesModel"}
FORBIDDEN_IN_NAMES = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")


def depth(element: ET.Element) -> int:
    """Nesting depth under and including ``element``."""
    deepest, stack = 0, [(element, 1)]
    while stack:
        current, level = stack.pop()
        deepest = max(deepest, level)
        stack.extend((child, level + 1) for child in current)
    return deepest


def violations(xml: str) -> list[str]:
    """Every rule the document breaks (empty when it loads in every 4.x release)."""
    root = ET.fromstring(xml)
    found: list[str] = []
    if depth(root) >= TINYXML2_DEPTH:
        found.append(f"nested {depth(root)} deep")
    model = {e.get("ID", ""): e.tag for e in root.findall("TreeNodesModel/*")}
    trees = {t.get("ID", ""): t for t in root.findall("BehaviorTree")}
    if root.get("main_tree_to_execute") not in trees:
        found.append("main_tree_to_execute names no tree")
    for ident in [*model, *trees]:
        if not MODEL_ID.fullmatch(ident):
            found.append(f"ID {ident!r} is not letters, digits and '_'")
        if ident in BUILTIN_NODE_IDS or ident in STRUCTURE or ident in ("Root", "root"):
            found.append(f"ID {ident!r} is reserved")
    if set(model) & set(trees):
        found.append(f"IDs both a leaf and a tree: {sorted(set(model) & set(trees))}")
    for kind in model.values():
        if kind not in ("Action", "Condition"):
            found.append(f"model of kind {kind}")
    names: dict[str, str] = {}
    for tree in trees.values():
        if len(tree) != 1:
            found.append(f"tree {tree.get('ID')} has {len(tree)} children")
        for element in tree.iter():
            if element is tree:
                continue
            name = element.get("name", "")
            if FORBIDDEN_IN_NAMES.search(name):
                found.append(f"control character in name {name!r}")
            if element.tag == "SubTree":
                if element.get("ID") not in trees or len(element) or "name" in element.attrib:
                    found.append(f"bad SubTree reference {element.attrib}")
            elif element.tag in COMPOSITES:
                if not len(element):
                    found.append(f"empty {element.tag}")
            elif element.tag not in model:
                found.append(f"leaf <{element.tag}> is not in the TreeNodesModel")
            elif len(element) or set(element.attrib) != {"name"}:
                found.append(f"leaf <{element.tag}> is not in the short form")
            elif names.setdefault(element.tag, name) != name:
                found.append(f"ID {element.tag} names both {names[element.tag]!r} and {name!r}")
    return found


def expanded(xml: str) -> list[tuple[str, str]]:
    """(type, name) of every node of the main tree in pre-order, SubTrees inlined.

    Types are ours (``Fallback``, ``Sequence``, ``Condition``, ``Action``), so the result
    compares with :func:`missionctl.bt.walk` of the exported tree.
    """
    root = ET.fromstring(xml)
    model = {e.get("ID"): e.tag for e in root.findall("TreeNodesModel/*")}
    trees = {t.get("ID"): t for t in root.findall("BehaviorTree")}
    nodes: list[tuple[str, str]] = []
    stack = [trees[root.get("main_tree_to_execute")][0]]
    while stack:
        element = stack.pop()
        if element.tag == "SubTree":
            stack.append(trees[element.get("ID")][0])
            continue
        kind = COMPOSITES.get(element.tag) or model[element.tag]
        nodes.append((kind, element.get("name", "")))
        stack.extend(reversed(list(element)))
    return nodes
