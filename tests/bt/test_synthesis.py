"""Back-chaining synthesis: the reference tree, cost choice, alternatives, and exact errors."""

from __future__ import annotations

import json

import pytest

from missionctl.bt import Node, synthesize, to_dict, to_json, walk
from missionctl.errors import CyclicDependency, TreeTooLarge, UnsatisfiableGoal
from missionctl.spec import Action, CapabilityLibrary, ConditionDecl, load_library
from tests.conftest import REFERENCE_LIBRARY


def F(name: str, *children: dict) -> dict:
    return {"type": "Fallback", "name": name, "children": list(children)}


def S(name: str, *children: dict) -> dict:
    return {"type": "Sequence", "name": name, "children": list(children)}


def C(name: str) -> dict:
    return {"type": "Condition", "name": name, "children": []}


def A(name: str) -> dict:
    return {"type": "Action", "name": name, "children": []}


def ensure(cond: str, action: str) -> dict:
    """Fallback(cond, action) for an action without preconditions."""
    return F(cond, C(cond), A(action))


TAKEOFF = F(
    "Is flying",
    C("Is flying"),
    S(
        "Takeoff",
        ensure("Has home location", "Set home location"),
        ensure("Is armed", "Arm"),
        ensure("In OFFBOARD mode", "Set flight mode OFFBOARD"),
        A("Takeoff"),
    ),
)
#: The reference task tree of DESIGN.md, pinned exactly.
REFERENCE_TREE = F(
    "At goal point",
    C("At goal point"),
    S("Follow path", TAKEOFF, ensure("Has path", "Update path"), A("Follow path")),
)
RETURN_HOME = F(
    "At home",
    C("At home"),
    S("Return home", TAKEOFF, ensure("Has home location", "Set home location"), A("Return home")),
)
REFERENCE_DEFAULT = S(
    "At home and Is landed",
    RETURN_HOME,
    F("Is landed", C("Is landed"), S("Land", RETURN_HOME, A("Land"))),
)


@pytest.fixture(scope="module")
def reference() -> CapabilityLibrary:
    return load_library(REFERENCE_LIBRARY)


def lib(*actions: Action, declared: tuple[str, ...] = ()) -> CapabilityLibrary:
    return CapabilityLibrary("t", actions, tuple(ConditionDecl(d) for d in declared))


def test_reference_task_tree_is_exactly_the_design(reference: CapabilityLibrary) -> None:
    result = synthesize(reference, "At goal point")
    assert json.loads(to_json(result.tree)) == REFERENCE_TREE
    assert result.unexpanded == ()
    assert result.cost == 6.0


def test_reference_default_tree_is_the_conjunction(reference: CapabilityLibrary) -> None:
    result = synthesize(reference, reference.default_goal)
    assert to_dict(result.tree) == REFERENCE_DEFAULT
    assert result.goal == ("At home", "Is landed")


def test_leaves_carry_library_primitives() -> None:
    library = lib(Action("Go", post=("There",), primitive="go_now"))
    leaves = [n for _, n in walk(synthesize(library, "There").tree) if n.is_leaf]
    assert [(n.type, n.primitive) for n in leaves] == [("Condition", "there"), ("Action", "go_now")]


def test_action_without_preconditions_stands_alone() -> None:
    tree = synthesize(lib(Action("Arm", post=("Is armed",))), ["Is armed"]).tree
    assert tree == Node.fallback("Is armed", Node.condition("Is armed"), Node.action("Arm"))


def test_sensed_precondition_stays_a_leaf_and_is_unexpanded() -> None:
    library = lib(
        Action("Inspect", pre=("Battery ok", "Camera on"), post=("Inspected",)),
        Action("Power camera", pre=("Battery ok",), post=("Camera on",)),
        declared=("Battery ok",),
    )
    result = synthesize(library, "Inspected")
    assert to_dict(result.tree) == F(
        "Inspected",
        C("Inspected"),
        S(
            "Inspect",
            C("Battery ok"),
            F("Camera on", C("Camera on"), S("Power camera", C("Battery ok"), A("Power camera"))),
            A("Inspect"),
        ),
    )
    assert result.unexpanded == ("Battery ok",)


def test_cheapest_total_cost_wins_over_cheapest_action() -> None:
    library = lib(
        Action("Fly direct", pre=("Mapped",), post=("There",), cost=1),
        Action("Map", post=("Mapped",), cost=10),
        Action("Drive", post=("There",), cost=5),
    )
    result = synthesize(library, "There")
    assert to_dict(result.tree) == ensure("There", "Drive")
    assert result.cost == 5.0


def test_ties_go_to_library_order() -> None:
    library = lib(Action("B", post=("X",), cost=2), Action("A", post=("X",), cost=2))
    assert to_dict(synthesize(library, "X").tree) == ensure("X", "B")


def test_alternatives_are_fallback_branches_ordered_by_cost() -> None:
    library = lib(
        Action("Walk", post=("There",), cost=9),
        Action("Fly", pre=("Armed",), post=("There",), cost=1),
        Action("Arm", post=("Armed",), cost=1),
        Action("Drive", post=("There",), cost=3),
    )
    result = synthesize(library, "There", alternatives=True)
    assert to_dict(result.tree) == F(
        "There",
        C("There"),
        S("Fly", ensure("Armed", "Arm"), A("Fly")),
        A("Drive"),
        A("Walk"),
    )
    assert to_dict(synthesize(library, "There").tree) == F(
        "There", C("There"), S("Fly", ensure("Armed", "Arm"), A("Fly"))
    )


def test_blocked_achiever_is_skipped_for_a_feasible_one() -> None:
    library = lib(
        Action("Teleport", pre=("Portal",), post=("There",), cost=1),
        Action("Walk", post=("There",), cost=9),
    )
    result = synthesize(library, "There", alternatives=True)
    assert to_dict(result.tree) == ensure("There", "Walk")


def test_conjunction_deduplicates_and_keeps_order() -> None:
    library = lib(Action("Arm", post=("Armed",)), Action("Home", post=("Homed",)))
    tree = synthesize(library, ["Homed", "Armed", "Homed"]).tree
    assert to_dict(tree) == S("Homed and Armed", ensure("Homed", "Home"), ensure("Armed", "Arm"))


def chain(n: int) -> CapabilityLibrary:
    """Actions a0..a{n-1}, each needing the condition of the one before."""
    actions = [Action("a0", post=("c0",))]
    actions += [Action(f"a{i}", pre=(f"c{i - 1}",), post=(f"c{i}",)) for i in range(1, n)]
    return lib(*actions)


def test_deep_chain_does_not_hit_the_recursion_limit() -> None:
    # 6,000 levels: synthesis itself has no depth limit (the tree's limits are checked after).
    result = synthesize(chain(3000), "c2999", limit=False)
    assert result.cost == 3000.0


def test_a_tree_too_deep_to_run_is_refused_with_its_chain() -> None:
    synthesize(chain(149), "c148")  # 298 levels
    with pytest.raises(TreeTooLarge) as info:
        synthesize(chain(3000), "c2999")
    assert str(info.value) == (
        "library 't': the tree for goal 'c2999' is 6,000 levels deep (limit 300): a chain of "
        "3,000 conditions, 'c2999' <- 'c2998' <- 'c2997' <- ... <- 'c0'"
    )


def diamonds(n: int) -> CapabilityLibrary:
    """Level i needs level i-1 twice (through a left and a right action): 2^n places at the top."""
    actions = [Action("base", post=("d0",))]
    for i in range(1, n + 1):
        actions += [
            Action(f"left {i}", pre=(f"d{i - 1}",), post=(f"l{i}",)),
            Action(f"right {i}", pre=(f"d{i - 1}",), post=(f"r{i}",)),
            Action(f"join {i}", pre=(f"l{i}", f"r{i}"), post=(f"d{i}",)),
        ]
    return lib(*actions)


def test_a_big_tree_without_diamonds_is_refused_too() -> None:
    # 100 goals, each needing 100 sensed conditions: no diamond, just many actions.
    actions = [
        Action(f"a{i}", pre=tuple(f"s{i}.{j}" for j in range(100)), post=(f"c{i}",))
        for i in range(100)
    ]
    declared = tuple(f"s{i}.{j}" for i in range(100) for j in range(100))
    goal = [f"c{i}" for i in range(100)]
    with pytest.raises(TreeTooLarge) as info:
        synthesize(lib(*actions, declared=declared), goal)
    assert str(info.value).endswith(
        "would have 10,401 nodes (limit 10,000): no subtree is shared; the goal reaches too many "
        "actions for one tree"
    )


def test_a_tree_too_big_to_export_is_refused_with_its_diamond() -> None:
    # 61 actions, 15.7 million nodes as a tree: refused in linear time, naming a diamond.
    library = diamonds(20)
    assert len(synthesize(library, "d9").tree.children) == 2  # 7,668 nodes: allowed
    with pytest.raises(TreeTooLarge) as info:
        synthesize(library, "d20")
    # Every level is a diamond; the message names the one that repeats the most nodes.
    assert str(info.value) == (
        "library 't': the tree for goal 'd20' would have 15,728,628 nodes (limit 10,000): "
        "'d10' (a subtree of 15,348 nodes) is needed in 1,024 places, through 'left 11' and "
        "'right 11'"
    )


def test_cycle_outside_the_goal_reach_is_ignored() -> None:
    library = lib(
        Action("Arm", post=("Armed",)),
        Action("P", pre=("Q",), post=("P",)),
        Action("Q", pre=("P",), post=("Q",)),
    )
    assert to_dict(synthesize(library, "Armed").tree) == ensure("Armed", "Arm")


# -- errors ---------------------------------------------------------------------------------


def test_goal_no_action_achieves(reference: CapabilityLibrary) -> None:
    with pytest.raises(UnsatisfiableGoal) as info:
        synthesize(reference, "At gaol point")
    assert str(info.value) == (
        f"{REFERENCE_LIBRARY}: goal 'At gaol point' is not achieved by any action "
        "(did you mean 'At goal point'?)"
    )


def test_goal_that_is_only_sensed() -> None:
    with pytest.raises(UnsatisfiableGoal) as info:
        synthesize(lib(Action("Arm", post=("Armed",)), declared=("Lit",)), "Lit")
    assert str(info.value) == (
        "library 't': goal 'Lit' is not achieved by any action (it is a sensed condition)"
    )


def test_goal_failing_through_preconditions_names_the_chain() -> None:
    library = lib(
        Action("A", pre=("Y",), post=("X",)),
        Action("B", pre=("Z",), post=("Y",)),
    )
    with pytest.raises(UnsatisfiableGoal) as info:
        synthesize(library, "X")
    assert str(info.value) == (
        "library 't': goal 'X' cannot be achieved: 'X' <- action 'A' needs 'Y' "
        "<- action 'B' needs 'Z'; 'Z' is not achieved by any action and is not declared "
        "in 'conditions'"
    )


def test_cycle_is_named() -> None:
    library = lib(
        Action("A", pre=("Y",), post=("X",)),
        Action("B", pre=("Z",), post=("Y",)),
        Action("C", pre=("X",), post=("Z",)),
    )
    with pytest.raises(CyclicDependency) as info:
        synthesize(library, "X")
    assert str(info.value) == (
        "library 't': cyclic dependency: 'X' -> 'Y' -> 'Z' -> 'X' (through actions 'A', 'B', 'C')"
    )


def test_self_cycle_is_named() -> None:
    with pytest.raises(CyclicDependency) as info:
        synthesize(lib(Action("Spin", pre=("Spun",), post=("Spun",))), "Spun")
    assert (
        str(info.value)
        == "library 't': cyclic dependency: 'Spun' -> 'Spun' (through actions 'Spin')"
    )


def test_empty_goal() -> None:
    with pytest.raises(UnsatisfiableGoal, match="the goal is empty"):
        synthesize(lib(Action("Arm", post=("Armed",))), [])
