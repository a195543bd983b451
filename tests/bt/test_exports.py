"""Every export of every library in capability_libraries/ parses: XML, DOT (through dot), JSON."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from hypothesis import given, settings

from missionctl.bt import (
    FORMATS,
    Node,
    export,
    from_dict,
    mission_trees,
    render,
    synthesize,
    to_btcpp,
    to_dict,
    to_dot,
    to_json,
    to_text,
    walk,
    write_tree,
    xml_id,
)
from missionctl.bt.export_btcpp import MAX_XML_DEPTH, xml_text
from missionctl.errors import SynthesisError
from missionctl.spec import Action, CapabilityLibrary, load_library
from tests.bt import btcpp_rules, strategies
from tests.conftest import LIBRARIES, REFERENCE_LIBRARY

LIBRARY_FILES = sorted(LIBRARIES.glob("*.yaml"))


def trees_of(library: CapabilityLibrary) -> dict[str, Node]:
    """The task tree of every task type, the default tree and the root trees, with alternatives."""
    trees: dict[str, Node] = {}
    for task_type in sorted(library.task_goals) or ["inspect"]:
        for alternatives in (False, True):
            task, default, root = mission_trees(library, task_type, alternatives=alternatives)
            suffix = "+alt" if alternatives else ""
            trees[f"task:{task_type}{suffix}"] = task
            trees[f"default{suffix}"] = default
            trees[f"root:{task_type}{suffix}"] = root
    return trees


CASES = [
    pytest.param(path, name, id=f"{path.stem}-{name}")
    for path in LIBRARY_FILES
    for name in trees_of(load_library(path))
]


def test_the_canonical_libraries_are_found() -> None:
    assert REFERENCE_LIBRARY in LIBRARY_FILES


@pytest.fixture(scope="module")
def dot_exe() -> str:
    exe = shutil.which("dot")
    if exe is None:
        pytest.fail("Graphviz 'dot' is not on the PATH; CI installs graphviz")
    return exe


@pytest.mark.parametrize(("path", "name"), CASES)
def test_btcpp_is_well_formed_and_models_every_id(path: Path, name: str) -> None:
    tree = trees_of(load_library(path))[name]
    xml = export(tree, "btcpp", tree_id="Main")
    root = ET.fromstring(xml)
    assert root.tag == "root"
    assert root.attrib == {"BTCPP_format": "4", "main_tree_to_execute": "Main"}
    assert root.findall("BehaviorTree")[0].get("ID") == "Main"
    assert btcpp_rules.violations(xml) == []
    # Nothing dropped, nothing invented, in order; leaves modelled with their own kind.
    assert btcpp_rules.expanded(xml) == [(n.type, n.name) for _, n in walk(tree)]
    modelled = [e.tag for e in root.findall("TreeNodesModel/*")]
    assert modelled == sorted(modelled, key=lambda kind: kind != "Action")


def unfold(dot: str) -> list[tuple[str, str]]:
    """(type, name) of the tree a DOT drawing denotes, unfolded from n0 in pre-order."""
    kinds = {"ellipse": "Condition", "box": "Action"}
    nodes: dict[str, tuple[str, str]] = {}
    edges: dict[str, list[str]] = {}
    for line in dot.splitlines():
        if m := re.fullmatch(r"  (n\d+) -> (n\d+);", line):
            edges.setdefault(m[1], []).append(m[2])
        elif m := re.fullmatch(r"  (n\d+) \[(.*)\];", line):
            attrs = dict(re.findall(r'(\w+)=("(?:[^"\\]|\\.)*"|[^,]+)', m[2]))
            text = {k: json.loads(v) if v.startswith('"') else v for k, v in attrs.items()}
            if "tooltip" in text:
                kind, name = text["tooltip"].split(": ", 1)
                nodes[m[1]] = (kind, name)
            else:
                nodes[m[1]] = (kinds[text["shape"]], text["label"])
    out, stack = [], ["n0"]
    while stack:
        ident = stack.pop()
        out.append(nodes[ident])
        stack.extend(reversed(edges.get(ident, [])))
    return out


@pytest.mark.parametrize(("path", "name"), CASES)
def test_dot_renders(path: Path, name: str, dot_exe: str) -> None:
    tree = trees_of(load_library(path))[name]
    dot = export(tree, "dot")
    result = subprocess.run(
        [dot_exe, "-Tsvg"], input=dot.encode(), capture_output=True, check=False
    )
    assert result.returncode == 0, result.stderr.decode()
    svg = ET.fromstring(result.stdout)
    assert svg.tag.endswith("svg")
    # One drawn node per node of the drawing, and the drawing unfolds to exactly the tree.
    groups = [g for g in svg.iter() if g.get("class") == "node"]
    assert len(groups) == dot.count(" [label=")
    assert unfold(dot) == [(n.type, n.name) for _, n in walk(tree)]


def test_dot_draws_a_shared_subtree_once() -> None:
    from tests.bt.test_synthesis import diamonds

    tree = synthesize(diamonds(9), "d9").tree
    dot = to_dot(tree)
    # 111 drawn nodes for a tree of 7,668: per level the join, left and right branches (a
    # Fallback, its condition, a Sequence and its action each), and the base condition's three.
    assert dot.count(" [label=") == 12 * 9 + 3
    assert unfold(dot) == [(n.type, n.name) for _, n in walk(tree)]


@pytest.mark.parametrize(("path", "name"), CASES)
def test_json_and_text_export(path: Path, name: str) -> None:
    library = load_library(path)
    tree = trees_of(library)[name]
    data = json.loads(export(tree, "json"))
    assert from_dict(data, library) == tree
    lines = export(tree, "text").splitlines()
    assert len(lines) == sum(1 for _ in walk(tree))


def test_every_format_is_exported() -> None:
    assert set(FORMATS) == {"text", "json", "dot", "btcpp"}


def test_dot_notation() -> None:
    tree = Node.fallback(
        "Is armed", Node.condition("Is armed"), Node.sequence("S", Node.action('Say "hi"'))
    )
    dot = to_dot(tree)
    assert 'n0 [label="?", shape=square' in dot
    assert 'n1 [label="Is armed", shape=ellipse' in dot
    assert 'n2 [label="→", shape=square' in dot
    assert 'n3 [label="Say \\"hi\\"", shape=box' in dot
    assert [line.strip() for line in dot.splitlines() if "->" in line] == [
        "n0 -> n1;",
        "n0 -> n2;",
        "n2 -> n3;",
    ]


def test_reference_text() -> None:
    tree = synthesize(load_library(REFERENCE_LIBRARY), "At goal point").tree
    assert to_text(tree).splitlines()[:6] == [
        "? At goal point",
        "├── (At goal point)",
        "└── → Follow path",
        "    ├── ? Is flying",
        "    │   ├── (Is flying)",
        "    │   └── → Takeoff",
    ]


def test_btcpp_ids_are_camel_case_and_unique() -> None:
    assert xml_id("Set flight mode OFFBOARD") == "SetFlightModeOffboard"
    assert xml_id("2 m clearance") == "N2MClearance"
    assert xml_id("xml thing") == "NXmlThing"
    assert xml_id("---") == "Node"
    # An action and a condition whose names give the same ID, and a clash with the tree ID.
    tree = Node.fallback(
        "Main", Node.condition("Takeoff"), Node.action("takeoff"), Node.action("Main")
    )
    xml = to_btcpp(tree, tree_id="Main")
    assert leaf_ids(xml) == ["Takeoff", "TakeoffAction", "MainAction"]
    assert btcpp_rules.violations(xml) == []


def leaf_ids(xml: str) -> list[str]:
    """The element names (IDs) of the main tree's leaves, in pre-order."""
    root = ET.fromstring(xml)
    (main,) = (
        t for t in root.iter("BehaviorTree") if t.get("ID") == root.get("main_tree_to_execute")
    )
    return [e.tag for e in main.iter() if len(e) == 0 and e.tag != "SubTree"]


def test_btcpp_ids_avoid_every_reserved_name() -> None:
    # The cases of issue 11 (an action "Sleep" bound BT.CPP's SleepNode, a condition "Timeout"
    # became a decorator, an action "root" became Root), a kind suffix that is itself a
    # built-in (ScriptCondition), and a tag of the format.
    tree = Node.sequence(
        "S",
        Node.action("Sleep"),
        Node.condition("Timeout"),
        Node.action("root"),
        Node.condition("Script"),
        Node.action("Action"),
        Node.condition("Sub tree"),
        Node.action("sleep"),
    )
    xml = to_btcpp(tree)
    assert leaf_ids(xml) == [
        "SleepAction",
        "TimeoutCondition",
        "RootAction",
        "ScriptCondition2",
        "ActionAction",
        "SubTreeCondition",
        "SleepAction2",
    ]
    assert btcpp_rules.violations(xml) == []


@pytest.mark.parametrize("tree_id", ["Root", "root", "Sleep", "Action", "My.tree", "a-b", "1st"])
def test_a_reserved_or_unsafe_tree_id_is_refused(tree_id: str) -> None:
    with pytest.raises(ValueError, match=f"tree ID '{re.escape(tree_id)}' is "):
        to_btcpp(Node.action("Go"), tree_id=tree_id)


def test_a_deep_tree_is_cut_into_subtrees_at_expanded_conditions() -> None:
    # A 300-deep chain nests 600 levels: each part stays within MAX_XML_DEPTH, the cuts are at
    # Fallbacks (conditions), and the parts inline back to exactly the tree.
    actions = [
        Action(f"Step {i}", pre=(f"C{i - 1}",) if i else (), post=(f"C{i}",)) for i in range(300)
    ]
    # Past the limits of synthesis (which py_trees needs), within what the export handles.
    tree = synthesize(CapabilityLibrary("deep", tuple(actions)), "C299", limit=False).tree
    assert max(d for d, _ in walk(tree)) == 599
    xml = to_btcpp(tree)
    root = ET.fromstring(xml)
    assert btcpp_rules.depth(root) <= MAX_XML_DEPTH
    assert btcpp_rules.violations(xml) == []
    parts = root.findall("BehaviorTree")[1:]
    # Cut only where needed: 600 levels in 10 trees of at most 61 (a Fallback every second
    # level is cut once its part is 59 or 60 deep).
    assert len(parts) == 9
    assert all(
        p[0].tag == "ReactiveFallback" and p.get("ID") == xml_id(p[0].get("name", "")) + "Tree"
        for p in parts
    )
    assert btcpp_rules.expanded(xml) == [(n.type, n.name) for _, n in walk(tree)]


def test_every_format_exports_a_600_deep_chain() -> None:
    # 1,200 levels: json.dumps, a recursive to_dict or from_dict, and ElementTree's serializer
    # of an uncut tree all pass the recursion limit.
    actions = [
        Action(f"a{i}", pre=(f"c{i - 1}",) if i else (), post=(f"c{i}",)) for i in range(600)
    ]
    tree = synthesize(CapabilityLibrary("deep", tuple(actions)), "c599", limit=False).tree
    texts = {fmt: export(tree, fmt) for fmt in FORMATS}
    assert texts["text"].count("\n") == texts["dot"].count("->") + 1 == 4 * 600 - 1
    assert to_json(from_dict(to_dict(tree))) == texts["json"].rstrip("\n")


def test_a_deep_tree_of_sequences_is_cut_too() -> None:
    tree = Node.action("Leaf")
    for i in range(150):
        tree = Node.sequence(f"S{i}", tree)
    xml = to_btcpp(tree)
    assert btcpp_rules.violations(xml) == []
    assert btcpp_rules.depth(ET.fromstring(xml)) <= MAX_XML_DEPTH
    assert btcpp_rules.expanded(xml) == [(n.type, n.name) for _, n in walk(tree)]


def test_from_dict_names_the_bad_node() -> None:
    bad = {
        "type": "Fallback",
        "name": "x",
        "children": [{"type": "Sequnce", "name": "y", "children": []}],
    }
    with pytest.raises(
        SynthesisError, match=r"^\$\.children\[0\]\.type: unknown node type 'Sequnce'$"
    ):
        from_dict(bad)


trees = strategies.trees(strategies.any_names, max_children=4, max_leaves=20)


# No deadline: a timed unit test fails on a loaded machine, not on slow code.
@settings(deadline=None)
@given(trees)
def test_json_round_trip(tree: Node) -> None:
    assert from_dict(json.loads(export(tree, "json"))) == tree
    # Written without json.dumps (which is recursive), in exactly its layout.
    for indent in (None, 0, 2):
        assert to_json(tree, indent=indent) == json.dumps(
            to_dict(tree), indent=indent, ensure_ascii=False
        )
    assert to_dict(from_dict(to_dict(tree))) == to_dict(tree)


# No deadline: a timed unit test fails on a loaded machine, not on slow code.
@settings(deadline=None)
@given(trees)
def test_btcpp_of_any_names_is_well_formed(tree: Node) -> None:
    xml = to_btcpp(tree)
    assert btcpp_rules.violations(xml) == []
    assert btcpp_rules.expanded(xml) == [(n.type, xml_text(n.name)) for _, n in walk(tree)]


@pytest.mark.parametrize("path", LIBRARY_FILES, ids=lambda p: p.stem)
def test_btcpp_root_with_subtrees(path: Path) -> None:
    task, default, root_node = mission_trees(load_library(path))
    xml = to_btcpp(root_node, tree_id="MainTree", subtrees={"Task": task, "Default": default})
    assert btcpp_rules.violations(xml) == []
    root = ET.fromstring(xml)
    trees = {t.get("ID"): t for t in root.findall("BehaviorTree")}
    assert list(trees)[:3] == ["MainTree", "Task", "Default"]
    assert root.get("main_tree_to_execute") == "MainTree"
    refs = [e.get("ID") for e in trees["MainTree"].iter("SubTree")]
    assert refs == ["Task", "Default"]
    # Each subtree replaces exactly its own nodes.
    assert btcpp_rules.expanded(xml) == [(n.type, n.name) for _, n in walk(root_node)]


def test_btcpp_writes_a_shared_subtree_once() -> None:
    # 'Has home location' is needed by Takeoff and Return home, 'At home' by the goal and by
    # Land, and 'Is flying' by the task tree and the default tree: each is one <BehaviorTree>,
    # referenced from every place it occurs.
    task, default, root_node = mission_trees(load_library(REFERENCE_LIBRARY))
    xml = to_btcpp(root_node, subtrees={"InspectTask": task, "DefaultBehaviour": default})
    root = ET.fromstring(xml)
    parts = [t.get("ID") for t in root.findall("BehaviorTree")][3:]
    assert parts == ["IsFlyingTree", "AtHomeTree", "HasHomeLocationTree"]
    refs = [e.get("ID") for e in root.iter("SubTree")]
    assert {part: refs.count(part) for part in parts} == {
        "IsFlyingTree": 2,
        "AtHomeTree": 2,
        "HasHomeLocationTree": 2,
    }
    # Only what is shared: the task tree alone has no part.
    assert len(ET.fromstring(to_btcpp(task)).findall("BehaviorTree")) == 1


def test_btcpp_of_a_diamond_library_is_linear() -> None:
    # 9 levels of diamonds: 7,668 nodes as a tree, 9 shared parts and 28 leaves in the file.
    from tests.bt.test_synthesis import diamonds

    tree = synthesize(diamonds(9), "d9").tree
    xml = to_btcpp(tree)
    assert sum(1 for _ in walk(tree)) == 7_668
    assert len(xml) < 20_000
    assert btcpp_rules.violations(xml) == []
    assert len(ET.fromstring(xml).findall("BehaviorTree")) == 10


def test_without_dot_no_renders_are_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    tree = synthesize(load_library(REFERENCE_LIBRARY), "At goal point").tree
    files = write_tree(tree, tmp_path / "t", tree_id="T")
    assert sorted(f.name for f in files) == ["t.dot", "t.json", "t.txt", "t.xml"]
    with pytest.raises(SynthesisError, match="Graphviz 'dot' is not on the PATH"):
        render(to_dot(tree), tmp_path / "t.svg")
