"""Every export of every library in capability_libraries/ parses: XML, DOT (through dot), JSON."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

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
    to_text,
    walk,
    write_tree,
    xml_id,
)
from missionctl.bt.export_btcpp import xml_text
from missionctl.errors import SynthesisError
from missionctl.spec import CapabilityLibrary, load_library
from tests.conftest import LIBRARIES, REFERENCE_LIBRARY

LIBRARY_FILES = sorted(LIBRARIES.glob("*.yaml"))
XML_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.-]*")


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
    root = ET.fromstring(export(tree, "btcpp", tree_id="Main"))
    assert root.tag == "root"
    assert root.attrib == {"BTCPP_format": "4", "main_tree_to_execute": "Main"}
    (behavior_tree,) = root.findall("BehaviorTree")
    assert behavior_tree.get("ID") == "Main"
    used: dict[str, str] = {}
    for element in behavior_tree.iter():
        if element is behavior_tree:
            continue
        assert element.tag in {"ReactiveFallback", "ReactiveSequence", "Action", "Condition"}
        if element.tag in {"Action", "Condition"}:
            ident = element.get("ID", "")
            assert XML_NAME.fullmatch(ident), ident
            assert used.setdefault(ident, element.tag) == element.tag, f"{ident} used as both"
            assert len(element) == 0
        else:
            assert len(element) > 0
    modelled = {e.get("ID"): e.tag for e in root.findall("TreeNodesModel/*")}
    assert modelled == used
    # The same node count as the model: nothing dropped, nothing invented.
    assert sum(1 for _ in behavior_tree.iter()) - 1 == sum(1 for _ in walk(tree))


@pytest.mark.parametrize(("path", "name"), CASES)
def test_dot_renders(path: Path, name: str, dot_exe: str) -> None:
    tree = trees_of(load_library(path))[name]
    result = subprocess.run(
        [dot_exe, "-Tsvg"], input=export(tree, "dot").encode(), capture_output=True, check=False
    )
    assert result.returncode == 0, result.stderr.decode()
    svg = ET.fromstring(result.stdout)
    assert svg.tag.endswith("svg")
    # One drawn node per tree node.
    groups = [g for g in svg.iter() if g.get("class") == "node"]
    assert len(groups) == sum(1 for _ in walk(tree))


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
    root = ET.fromstring(to_btcpp(tree, tree_id="Main"))
    ids = [e.get("ID") for e in root.iter() if e.tag in {"Action", "Condition"}]
    assert ids[:3] == ["Takeoff", "Takeoff2", "Main2"]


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


names = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=12)
leaves = st.builds(Node.condition, names) | st.builds(Node.action, names)
trees = st.recursive(
    leaves,
    lambda kids: st.builds(
        lambda kind, name, children: Node(kind, name, tuple(children)),
        st.sampled_from(["Fallback", "Sequence"]),
        names,
        st.lists(kids, min_size=1, max_size=4),
    ),
    max_leaves=20,
)


@given(trees)
def test_json_round_trip(tree: Node) -> None:
    assert from_dict(json.loads(export(tree, "json"))) == tree
    assert to_dict(from_dict(to_dict(tree))) == to_dict(tree)


@given(trees)
def test_btcpp_of_any_names_is_well_formed(tree: Node) -> None:
    root = ET.fromstring(to_btcpp(tree))
    names = [e.get("name") for e in root.iter() if e.get("name") is not None]
    assert names == [xml_text(n.name) for _, n in walk(tree)]


@pytest.mark.parametrize("path", LIBRARY_FILES, ids=lambda p: p.stem)
def test_btcpp_root_with_subtrees(path: Path) -> None:
    task, default, root_node = mission_trees(load_library(path))
    xml = to_btcpp(root_node, tree_id="Root", subtrees={"Task": task, "Default": default})
    root = ET.fromstring(xml)
    trees = {t.get("ID"): t for t in root.findall("BehaviorTree")}
    assert list(trees) == ["Root", "Task", "Default"]
    assert root.get("main_tree_to_execute") == "Root"
    refs = [e.get("ID") for e in trees["Root"].iter("SubTree")]
    assert refs == ["Task", "Default"]
    assert not list(trees["Task"].iter("SubTree")) and not list(trees["Default"].iter("SubTree"))
    # Each subtree replaces exactly its own nodes.
    counts = {ident: sum(1 for _ in t.iter()) - 1 for ident, t in trees.items()}
    assert counts["Task"] == sum(1 for _ in walk(task))
    assert counts["Default"] == sum(1 for _ in walk(default))
    assert counts["Root"] - 2 + counts["Task"] + counts["Default"] == sum(
        1 for _ in walk(root_node)
    )
    used = {
        e.get("ID") for t in trees.values() for e in t.iter() if e.tag in {"Action", "Condition"}
    }
    modelled = {e.get("ID") for e in root.findall("TreeNodesModel/*")}
    assert used == modelled


def test_without_dot_no_renders_are_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    tree = synthesize(load_library(REFERENCE_LIBRARY), "At goal point").tree
    files = write_tree(tree, tmp_path / "t", tree_id="T")
    assert sorted(f.name for f in files) == ["t.dot", "t.json", "t.txt", "t.xml"]
    with pytest.raises(SynthesisError, match="Graphviz 'dot' is not on the PATH"):
        render(to_dot(tree), tmp_path / "t.svg")
