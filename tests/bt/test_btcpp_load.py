"""Every BehaviorTree.CPP export loads in the real BT.CPP (behaviortreepy) and ticks to SUCCESS.

behaviortreepy bundles BT.CPP 4.8.2. Each document is loaded in a fresh factory with each ID of
its TreeNodesModel registered: an action as a stateful action that takes two ticks and then
makes its postconditions true, a condition as a read of the world (``tests/bt/world.py``, the
world the py_trees tests use). The rules that 4.8.2 does not check are in ``btcpp_rules``.
"""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import behaviortreepy as bt
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.bt import HAS_TASK, IDLE_TIMEOUT_ELAPSED, Node, Outcome, export, write_mission_trees
from missionctl.bt.btcpp_names import BUILTIN_NODE_IDS, FORMAT_ELEMENTS
from missionctl.bt.mission_trees import (
    DEFAULT_TREE_ID,
    ROOT_TREE_ID,
    mission_trees,
    task_tree_id,
)
from missionctl.bt.tree import library_primitive
from missionctl.spec import Action, CapabilityLibrary, ConditionDecl, load_library, load_mission
from tests.bt import btcpp_rules, strategies
from tests.bt.libraries import with_chain
from tests.bt.world import World
from tests.conftest import EXAMPLES, LIBRARIES, CliRun

LIBRARY_FILES = sorted(LIBRARIES.glob("*.yaml"))
MISSION_FILES = sorted(
    p for p in EXAMPLES.rglob("*.yaml") if yaml.safe_load(p.read_text()).get("kind") == "Mission"
)
#: Built-ins of other 4.x releases than 4.8.2: 4.0 only, old-names builds, 4.10.
NOT_IN_482 = {"ManualSelector", "SequenceStar", "TryCatch"}
_STATUS = {
    Outcome.RUNNING: bt.NodeStatus.RUNNING,
    Outcome.SUCCESS: bt.NodeStatus.SUCCESS,
    Outcome.FAILURE: bt.NodeStatus.FAILURE,
}


def registered_builtins() -> set[str]:
    """The node IDs a fresh 4.8.2 factory registers, asked of the factory itself.

    The bindings list no manifests, but registering an ID the factory has raises "already
    registered". The candidates are every identifier in the extension's binary (BT.CPP is
    linked in, so each built-in's name is there), and each suffix of one starting with a
    capital: the linker stores "Fallback" as the tail of "ReactiveFallback".
    """
    binary = Path(bt._behaviortreepy.__file__).read_bytes()
    candidates = set()
    for match in re.findall(rb"[A-Za-z0-9_]{2,64}", binary):
        word = match.decode()
        candidates.update(word[i:] for i in range(len(word)) if word[i].isupper())
    factory = bt.BehaviorTreeFactory()
    found = set()
    for ident in sorted(candidates):
        try:
            factory.register_simple_action(ident, lambda node: bt.NodeStatus.SUCCESS)
        except RuntimeError as exc:
            assert str(exc) == f"ID [{ident}] already registered"
            found.add(ident)
    return found


def test_the_reserved_builtins_are_the_librarys() -> None:
    found = registered_builtins()
    assert len(found) == 41
    assert found == set(BUILTIN_NODE_IDS) - NOT_IN_482
    # The format's own tags are not node IDs (SubTree is both).
    assert found & set(FORMAT_ELEMENTS) == {"SubTree"}


@dataclass
class Phase:
    """Set ``true`` and clear ``false`` in the world, then tick until ``goal`` holds."""

    goal: tuple[str, ...]
    true: tuple[str, ...] = ()
    false: tuple[str, ...] = ()


@dataclass
class Case:
    label: str
    xml: str
    library: CapabilityLibrary
    phases: list[Phase] = field(default_factory=list)


def phases_for(tree_id: str, library: CapabilityLibrary, task_goal: tuple[str, ...]) -> list[Phase]:
    """A task tree reaches its goal; a root first runs its task, then its default behaviour."""
    if tree_id == DEFAULT_TREE_ID:
        return [Phase(library.default_goal)]
    if tree_id == ROOT_TREE_ID:
        return [
            Phase(task_goal, true=(HAS_TASK,)),
            Phase(library.default_goal, true=(IDLE_TIMEOUT_ELAPSED,), false=(HAS_TASK,)),
        ]
    return [Phase(task_goal)]


def load(xml: str, world: World) -> bt.Tree:
    """The document as a BT.CPP tree, each model ID bound to the world's primitive for it."""
    root = ET.fromstring(xml)
    names = {e.tag: e.get("name") for t in root.iter("BehaviorTree") for e in t.iter()}
    registry = world.registry(extra=(HAS_TASK, IDLE_TIMEOUT_ELAPSED))
    factory = bt.BehaviorTreeFactory()
    for model in root.findall("TreeNodesModel/*"):
        ident, name = model.get("ID"), names[model.get("ID")]
        primitive = library_primitive(model.tag, name, world.library)
        if model.tag == "Action":
            act, halt = registry.action(primitive)
            step = lambda node, act=act: _STATUS[act()]  # noqa: E731
            stop = lambda node, halt=halt: halt()  # noqa: E731
            factory.register_simple_stateful_action(ident, step, step, stop)
        else:
            sense = registry.condition(primitive)
            check = lambda node, s=sense: bt.NodeStatus.SUCCESS if s() else bt.NodeStatus.FAILURE  # noqa: E731
            factory.register_simple_condition(ident, check)
    return factory.create_tree_from_text(xml)


def run(case: Case) -> None:
    """Load the case and tick each phase to SUCCESS within two ticks per action and one more."""
    library = case.library
    world = World(library, durations={a.name: 2 for a in library.actions})
    # Sensed conditions (declared, produced by no action) hold: nothing could make them.
    world.true |= {d.name for d in library.conditions} - library.produced_conditions
    tree = load(case.xml, world)
    bound = 2 * len(library.actions) + 1
    for phase in case.phases:
        world.true |= set(phase.true)
        world.true -= set(phase.false)
        statuses = []
        for _ in range(bound):
            statuses.append(tree.tick_once())
            if statuses[-1] != bt.NodeStatus.RUNNING:
                break
        assert statuses[-1] == bt.NodeStatus.SUCCESS, f"{case.label}: {statuses}"
        assert set(phase.goal) <= world.true, case.label
    assert world.violations == [], case.label
    assert btcpp_rules.violations(case.xml) == [], case.label


def library_cases(library: CapabilityLibrary, label: str) -> list[Case]:
    """The task, default and root documents of every task type, as ``synth MISSION`` writes."""
    cases = []
    for alternatives in (False, True):
        for task_type in sorted(library.task_goals) or ["inspect"]:
            task, default, root = mission_trees(library, task_type, alternatives=alternatives)
            task_id, goal = task_tree_id(task_type), library.goal_for_task_type(task_type)
            documents = {
                task_id: export(task, "btcpp", tree_id=task_id),
                DEFAULT_TREE_ID: export(default, "btcpp", tree_id=DEFAULT_TREE_ID),
                ROOT_TREE_ID: export(
                    root,
                    "btcpp",
                    tree_id=ROOT_TREE_ID,
                    subtrees={task_id: task, DEFAULT_TREE_ID: default},
                ),
            }
            for tree_id, xml in documents.items():
                name = f"{label} {task_type} {tree_id}{' +alt' if alternatives else ''}"
                cases.append(Case(name, xml, library, phases_for(tree_id, library, goal)))
    return cases


@pytest.mark.parametrize("path", LIBRARY_FILES, ids=lambda p: p.stem)
def test_every_library_export_loads_and_ticks(path: Path) -> None:
    for case in library_cases(load_library(path), path.stem):
        run(case)


def mission_cases(mission_path: Path, out_dir: Path, alternatives: bool) -> list[Case]:
    """Every ``.xml`` that ``synth MISSION -o DIR`` writes, with its agent's library."""
    mission = load_mission(mission_path)
    summary = write_mission_trees(mission, out_dir, alternatives=alternatives, renders=False)
    libraries = {a.name: a.library for a in mission.agents}
    cases = []
    for agent in summary["agents"]:
        library = libraries[agent["agent"]]
        goal: tuple[str, ...] = ()
        for tree in agent["trees"]:
            # A root follows its task tree in the summary; it has no goal of its own.
            goal = tuple(tree["goal"]) if tree["goal"] is not None else goal
            (xml_file,) = (f for f in tree["files"] if f.endswith(".xml"))
            xml = (out_dir / xml_file).read_text()
            assert ET.fromstring(xml).get("main_tree_to_execute") == tree["tree_id"]
            phases = phases_for(tree["tree_id"], library, goal)
            cases.append(Case(xml_file, xml, library, phases))
    return cases


@pytest.mark.parametrize("alternatives", [False, True], ids=["plain", "alternatives"])
@pytest.mark.parametrize("path", MISSION_FILES, ids=lambda p: f"{p.parent.name}-{p.stem}")
def test_every_mission_export_loads_and_ticks(
    path: Path, alternatives: bool, tmp_path: Path
) -> None:
    cases = mission_cases(path, tmp_path, alternatives)
    agents = load_mission(path).agents
    assert len(cases) == 3 * len(agents)
    for case in cases:
        run(case)


def test_the_examples_are_found() -> None:
    assert EXAMPLES / "field_demo" / "mission.yaml" in MISSION_FILES
    assert len(MISSION_FILES) >= 4


def test_names_that_clash_with_builtins_load_and_tick() -> None:
    # Issue 11: an action "Sleep" bound BT.CPP's SleepNode, a condition "Timeout" became a
    # decorator and an action "root" became Root. Also a sensed condition "Sequence".
    library = CapabilityLibrary(
        "clash",
        (
            Action("Sleep", post=("Rested",)),
            Action("Script", post=("Timeout",)),
            Action("root", pre=("Rested", "Timeout", "Sequence"), post=("At goal point",)),
            Action("Action", pre=("Rested",), post=("At home",)),
            Action("SubTree", pre=("At home",), post=("Is landed",)),
        ),
        (ConditionDecl("Sequence"),),
    )
    for case in library_cases(library, "clash"):
        run(case)


def test_a_145_deep_chain_loads_and_ticks(
    cli: CliRun, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The reference library with 'Update path' needing a chain of 145 conditions: 294 levels,
    # near the limit of 300 (BT.CPP 4.10 refused 256, 4.6 100). Without dot on the PATH:
    # drawing trees of 600 nodes takes seconds and is not tested here.
    monkeypatch.setenv("PATH", str(tmp_path / "no-dot"))
    text = with_chain(145, name="Map part", condition="Mapped ")
    (tmp_path / "deep.yaml").write_text(text)
    mission = (EXAMPLES / "field_demo" / "mission.yaml").read_text()
    mission = mission.replace("../../capability_libraries/px4_quadrotor.yaml", "deep.yaml")
    (tmp_path / "mission.yaml").write_text(mission)
    code, _, err = cli("synth", str(tmp_path / "mission.yaml"), "-o", str(tmp_path / "out"))
    assert (code, err) == (0, f"wrote 36 files for 3 agents under {tmp_path / 'out'}\n")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    library = load_library(tmp_path / "deep.yaml")
    xml = (tmp_path / "out" / "uav1" / "task_inspect.xml").read_text()
    assert len(ET.fromstring(xml).findall("BehaviorTree")) == 5  # cut at 59-60 levels
    for agent in summary["agents"][:1]:
        goal: tuple[str, ...] = ()
        for tree in agent["trees"]:
            goal = tuple(tree["goal"]) if tree["goal"] is not None else goal
            (xml_file,) = (f for f in tree["files"] if f.endswith(".xml"))
            xml = (tmp_path / "out" / xml_file).read_text()
            run(Case(xml_file, xml, library, phases_for(tree["tree_id"], library, goal)))


reserved = st.sampled_from(
    [*BUILTIN_NODE_IDS, *FORMAT_ELEMENTS, "Root", "root", "Main tree", "sleep action"]
)
trees = strategies.trees(reserved | strategies.any_names, max_children=3, max_leaves=12)


@settings(max_examples=60, deadline=None)
@given(trees)
def test_any_tree_loads(tree: Node) -> None:
    xml = export(tree, "btcpp")
    factory = bt.BehaviorTreeFactory()
    for model in ET.fromstring(xml).findall("TreeNodesModel/*"):
        if model.tag == "Action":
            factory.register_simple_action(model.get("ID"), lambda n: bt.NodeStatus.SUCCESS)
        else:
            factory.register_simple_condition(model.get("ID"), lambda n: bt.NodeStatus.FAILURE)
    factory.create_tree_from_text(xml).tick_once()
    assert btcpp_rules.violations(xml) == []
