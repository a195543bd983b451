"""The py_trees runtime: synthesized trees reach their goal, react to events, and halt."""

from __future__ import annotations

import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.bt import (
    HAS_TASK,
    IDLE_TIMEOUT_ELAPSED,
    Node,
    Outcome,
    PrimitiveRegistry,
    TreeRunner,
    UnboundPrimitive,
    mission_trees,
    synthesize,
)
from missionctl.spec import Action, CapabilityLibrary, ConditionDecl, load_library
from tests.bt.world import World
from tests.conftest import REFERENCE_LIBRARY


@st.composite
def worlds(draw: st.DrawFn) -> tuple[World, str]:
    """A random acyclic library, a goal some action achieves, and a world it can be reached in.

    Conditions are ranked c0..cN; an action's preconditions all rank below its postconditions,
    so no dependency cycle exists. Every condition no action produces is declared (sensed) and
    initially true; some produced conditions are initially true too.
    """
    n = draw(st.integers(2, 10))
    conds = [f"c{i}" for i in range(n)]
    actions = []
    for k in range(draw(st.integers(1, 14))):
        cut = draw(st.integers(1, n - 1))
        post = draw(st.lists(st.sampled_from(conds[cut:]), min_size=1, max_size=2, unique=True))
        pre = draw(st.lists(st.sampled_from(conds[:cut]), max_size=3, unique=True))
        cost = draw(st.integers(1, 4))
        actions.append(Action(f"a{k}", tuple(pre), tuple(post), float(cost)))
    produced = sorted({c for a in actions for c in a.post})
    sensed = [c for c in conds if c not in produced]
    library = CapabilityLibrary("random", tuple(actions), tuple(ConditionDecl(c) for c in sensed))
    goal = draw(st.sampled_from(produced))
    initially = draw(st.sets(st.sampled_from(produced)))
    durations = {a.name: draw(st.integers(1, 3)) for a in actions}
    return World(library, set(sensed) | initially, durations), goal


@settings(max_examples=100, deadline=None)
@given(worlds(), st.booleans())
def test_synthesized_tree_reaches_its_goal_in_bounded_ticks(
    case: tuple[World, str], alternatives: bool
) -> None:
    world, goal = case
    tree = synthesize(world.library, goal, alternatives=alternatives).tree
    runner = TreeRunner(tree, world.registry())
    # Conditions only ever become true here, so each action runs to completion at most once.
    bound = sum(world.durations.values()) + 1
    outcomes = []
    for _ in range(bound):
        outcomes.append(runner.tick())
        if outcomes[-1] is Outcome.SUCCESS:
            break
    assert outcomes[-1] is Outcome.SUCCESS, outcomes
    assert set(outcomes[:-1]) <= {Outcome.RUNNING}
    assert goal in world.true
    assert world.violations == []
    assert world.halted == []


@pytest.fixture
def reference() -> CapabilityLibrary:
    return load_library(REFERENCE_LIBRARY)


PX4_DURATIONS = {"Takeoff": 3, "Follow path": 5, "Return home": 4, "Land": 2}


def test_disarm_mid_flight_re_runs_arm(reference: CapabilityLibrary) -> None:
    world = World(reference, durations=PX4_DURATIONS)
    runner = TreeRunner(synthesize(reference, "At goal point").tree, world.registry(), reference)
    disarmed = False
    for _ in range(40):
        outcome = runner.tick()
        if outcome is Outcome.SUCCESS:
            break
        if runner.running_action == "Follow path" and not disarmed:
            assert world.progress["Follow path"] == 1
            world.true -= {"Is armed", "Is flying"}  # the vehicle disarms and drops
            disarmed = True
    assert outcome is Outcome.SUCCESS
    assert world.started == [
        "Set home location",
        "Arm",
        "Set flight mode OFFBOARD",
        "Takeoff",
        "Update path",
        "Follow path",
        "Arm",
        "Takeoff",
        "Follow path",
    ]
    assert world.halted == ["Follow path"]
    assert world.violations == []


def test_condition_true_again_preempts_and_halts_the_running_action(
    reference: CapabilityLibrary,
) -> None:
    world = World(reference, durations=PX4_DURATIONS)
    runner = TreeRunner(synthesize(reference, "At goal point").tree, world.registry())
    while runner.running_action != "Takeoff":
        assert runner.tick() is Outcome.RUNNING
    world.true.add("At goal point")  # e.g. the operator moved the point to where we are
    assert runner.tick() is Outcome.SUCCESS
    assert world.halted == ["Takeoff"]
    assert runner.running_action is None


def test_root_tree_switches_between_task_and_default(reference: CapabilityLibrary) -> None:
    world = World(reference, durations=PX4_DURATIONS)
    trees = mission_trees(reference, "inspect")
    runner = TreeRunner(trees.root, world.registry(extra=(HAS_TASK, IDLE_TIMEOUT_ELAPSED)))
    # No task and not idle long enough: nothing to do.
    assert runner.tick() is Outcome.FAILURE
    assert world.started == []
    world.true.add(HAS_TASK)
    while runner.tick() is Outcome.RUNNING:
        pass
    assert "At goal point" in world.true
    # Task done and withdrawn; after the idle timeout the default tree flies home and lands.
    world.true -= {HAS_TASK, "At goal point"}
    world.true.add(IDLE_TIMEOUT_ELAPSED)
    assert runner.tick() is Outcome.RUNNING
    assert runner.running_action == "Return home"
    # A new task pre-empts the default behaviour on the next tick and halts Return home.
    world.true.add(HAS_TASK)
    assert runner.tick() is Outcome.RUNNING
    assert world.halted == ["Return home"]
    assert runner.running_action == "Follow path"
    world.true.discard(HAS_TASK)
    while runner.tick() is Outcome.RUNNING:
        pass
    assert {"At home", "Is landed"} <= world.true
    assert world.started[-2:] == ["Return home", "Land"]
    assert world.violations == []


def test_halt_stops_the_running_action(reference: CapabilityLibrary) -> None:
    world = World(reference, durations=PX4_DURATIONS)
    runner = TreeRunner(synthesize(reference, "At goal point").tree, world.registry())
    for _ in range(2):
        runner.tick()
    assert runner.running_action == "Takeoff"
    runner.halt()
    assert world.halted == ["Takeoff"]
    assert runner.ticks == 2


def test_unbound_primitive_fails_before_the_first_tick() -> None:
    registry = PrimitiveRegistry()
    registry.register_condition("is_armed", lambda: False)
    tree = Node.fallback("Is armed", Node.condition("Is armed"), Node.action("Arm"))
    with pytest.raises(UnboundPrimitive, match="no action primitive 'arm' is bound"):
        TreeRunner(tree, registry)


def test_failed_action_fails_the_tree() -> None:
    registry = PrimitiveRegistry()
    registry.register_condition("is_armed", lambda: False)
    registry.register_action("arm", lambda: Outcome.FAILURE)
    tree = Node.fallback("Is armed", Node.condition("Is armed"), Node.action("Arm"))
    assert TreeRunner(tree, registry).tick() is Outcome.FAILURE


def test_synthesis_and_export_never_import_py_trees() -> None:
    code = (
        "import sys\n"
        "from missionctl.bt import synthesize, export, mission_trees, FORMATS\n"
        "from missionctl.spec import load_library\n"
        f"lib = load_library({str(REFERENCE_LIBRARY)!r})\n"
        "for fmt in FORMATS: export(mission_trees(lib).root, fmt)\n"
        "assert 'py_trees' not in sys.modules, 'py_trees imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def behaviours(runner: TreeRunner) -> int:
    """py_trees behaviours built for a runner, the shared subtrees' included."""
    from missionctl.bt.runtime import SharedSubtree

    seen, stack, count = set(), [runner.root], 0
    while stack:
        current = stack.pop()
        count += 1
        stack.extend(current.children)
        if isinstance(current, SharedSubtree) and id(current._target) not in seen:
            seen.add(id(current._target))
            stack.append(current._target.root)
    return count


def test_a_diamond_library_runs_once_per_distinct_subtree() -> None:
    # 9 levels of diamonds: 7,668 nodes as a tree (the base action needed 512 times over),
    # built once each; it reaches its goal, starting each action once.
    from tests.bt.test_synthesis import diamonds

    library = diamonds(9)
    world = World(library, durations={a.name: 2 for a in library.actions})
    runner = TreeRunner(synthesize(library, "d9").tree, world.registry())
    assert behaviours(runner) == 129  # 111 distinct nodes and 18 places of shared subtrees
    outcomes = [runner.tick() for _ in range(2 * len(library.actions) + 1)]
    assert outcomes[-1] == Outcome.SUCCESS
    assert sorted(world.started) == sorted(a.name for a in library.actions)
    assert world.violations == [] and world.halted == []


def two_places() -> tuple[Node, World, TreeRunner]:
    """'Go' (a shared subtree) under 'first' (if Early) and under 'second' (if Late)."""
    go = Node.fallback("There", Node.condition("There"), Node.action("Go"))
    tree = Node.fallback(
        "Root",
        Node.sequence("first", Node.condition("Early"), go),
        Node.sequence("second", Node.condition("Late"), go),
    )
    library = CapabilityLibrary("share", (Action("Go", post=("There",)),))
    world = World(library, true={"Late"}, durations={"Go": 3})
    return tree, world, TreeRunner(tree, world.registry(extra=("Early", "Late")))


def test_a_shared_action_taken_over_by_another_branch_is_not_halted() -> None:
    # 'Go' (a shared subtree) runs under 'second'; when 'first' becomes possible, the same
    # running subtree is ticked there first, then 'second' is stopped. Separate copies would
    # start Go again and then halt it; one shared subtree simply goes on running.
    _tree, world, runner = two_places()
    assert runner.tick() == Outcome.RUNNING and runner.running_action == "Go"
    world.true.add("Early")
    assert runner.tick() == Outcome.RUNNING and runner.running_action == "Go"
    assert runner.tick() == Outcome.SUCCESS
    assert (world.started, world.halted) == (["Go"], [])
    # Stopping the tree halts a running shared action once.
    world.true.discard("There")
    assert runner.tick() == Outcome.RUNNING
    runner.halt()
    assert world.halted == ["Go"]


def test_the_deepest_tree_allowed_runs() -> None:
    # A chain of 149 preconditions (298 levels, the limit is 300) under the root tree (2 more):
    # py_trees ticks by recursion, which is why the limit is there.
    actions = tuple(
        Action(f"a{i}", pre=(f"c{i - 1}",) if i else (), post=(f"c{i}",)) for i in range(149)
    )
    library = CapabilityLibrary(
        "deep", actions, task_goals={"inspect": ("c148",)}, default_goal=("c0",)
    )
    world = World(library, true={HAS_TASK}, durations={a.name: 2 for a in actions})
    extra = (HAS_TASK, IDLE_TIMEOUT_ELAPSED)
    runner = TreeRunner(mission_trees(library).root, world.registry(extra=extra))
    outcomes = [runner.tick() for _ in range(150)]
    assert outcomes == [Outcome.RUNNING] * 149 + [Outcome.SUCCESS]
    assert world.started == [a.name for a in actions] and world.violations == []
