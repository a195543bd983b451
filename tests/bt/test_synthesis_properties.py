"""Properties of synthesis on random libraries: optimal choices, and cycles named, never hangs."""

from __future__ import annotations

import itertools
import re

from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.bt import Node, synthesize, to_dict
from missionctl.errors import CyclicDependency, UnsatisfiableGoal
from missionctl.spec import Action, CapabilityLibrary, ConditionDecl


def naive(library: CapabilityLibrary, goal: str) -> Node:
    """Oracle: plain recursive back-chaining with no memo, over an acyclic library."""
    index = {a.name: i for i, a in enumerate(library.actions)}

    def cost(cond: str) -> float:
        found = [a for a in library.actions if cond in a.post]
        if not found:
            return 0.0
        return min(a.cost + sum(cost(p) for p in a.pre) for a in found)

    def expand(cond: str) -> Node:
        found = [a for a in library.actions if cond in a.post]
        if not found:
            return Node.condition(cond)
        best = min(found, key=lambda a: (a.cost + sum(map(cost, a.pre)), index[a.name]))
        leaf = Node.action(best.name)
        body = Node.sequence(best.name, *map(expand, best.pre), leaf) if best.pre else leaf
        return Node.fallback(cond, Node.condition(cond), body)

    return expand(goal)


@st.composite
def acyclic(draw: st.DrawFn) -> tuple[CapabilityLibrary, str]:
    n = draw(st.integers(2, 8))
    conds = [f"c{i}" for i in range(n)]
    actions = []
    for k in range(draw(st.integers(1, 10))):
        cut = draw(st.integers(1, n - 1))
        post = draw(st.lists(st.sampled_from(conds[cut:]), min_size=1, max_size=2, unique=True))
        pre = draw(st.lists(st.sampled_from(conds[:cut]), max_size=3, unique=True))
        actions.append(Action(f"a{k}", tuple(pre), tuple(post), float(draw(st.integers(1, 3)))))
    produced = {c for a in actions for c in a.post}
    declared = tuple(ConditionDecl(c) for c in conds if c not in produced)
    return CapabilityLibrary("r", tuple(actions), declared), draw(st.sampled_from(sorted(produced)))


@settings(max_examples=100, deadline=None)
@given(acyclic())
def test_memoized_synthesis_matches_the_naive_oracle(case: tuple[CapabilityLibrary, str]) -> None:
    library, goal = case
    assert to_dict(synthesize(library, goal).tree) == to_dict(naive(library, goal))


@st.composite
def any_library(draw: st.DrawFn) -> tuple[CapabilityLibrary, str]:
    """Actions over a few conditions with no ordering: cycles are likely."""
    conds = [f"c{i}" for i in range(draw(st.integers(1, 6)))]
    names = st.sampled_from(conds)
    actions = tuple(
        Action(
            f"a{k}",
            tuple(draw(st.lists(names, max_size=3, unique=True))),
            tuple(draw(st.lists(names, min_size=1, max_size=2, unique=True))),
        )
        for k in range(draw(st.integers(1, 8)))
    )
    declared = tuple(ConditionDecl(c) for c in conds if draw(st.booleans()))
    return CapabilityLibrary("r", actions, declared), draw(names)


@settings(max_examples=300, deadline=None)
@given(any_library())
def test_any_library_gives_a_tree_or_names_a_real_cycle(
    case: tuple[CapabilityLibrary, str],
) -> None:
    library, goal = case
    try:
        result = synthesize(library, goal)
    except CyclicDependency as exc:
        chain = re.search(r"cyclic dependency: (.*) \(through actions (.*)\)$", str(exc))
        assert chain is not None, str(exc)
        cycle = re.findall(r"'([^']*)'", chain.group(1))
        via = re.findall(r"'([^']*)'", chain.group(2))
        assert cycle[0] == cycle[-1] and len(via) == len(cycle) - 1
        by_name = {a.name: a for a in library.actions}
        for (cond, pre), action in zip(itertools.pairwise(cycle), via, strict=True):
            assert cond in by_name[action].post and pre in by_name[action].pre
    except UnsatisfiableGoal as exc:
        assert f"goal '{goal}'" in str(exc)
    else:
        assert result.tree.type in {"Fallback", "Sequence"}
        assert set(result.unexpanded) <= {d.name for d in library.conditions}
