"""Back-chaining synthesis of a behaviour tree from a capability library.

Start from a goal condition C. If some action achieves C, C becomes
``Fallback(C, Sequence(pre_1 ... pre_n, A))`` (or ``Fallback(C, A)`` when A has no
preconditions), and every precondition that some action achieves is expanded the same way. A
precondition that no action achieves but the library declares in ``conditions:`` is sensed: it
stays a Condition leaf and is reported in :attr:`SynthesisResult.unexpanded`.

The work is linear in the size of the part of the library reachable from the goal: the
dependency graph (condition -> preconditions of its achievers) is ordered once with
:mod:`graphlib` (which also finds cycles), then costs and subtrees are computed once per
condition in that order and shared wherever the condition is needed.

Cost of a condition: 0 when it is sensed; otherwise the lowest total cost of its achievers,
where the total cost of an action is its own cost plus the costs of its preconditions. Shared
sub-goals are counted once per precondition that needs them (an additive estimate). Ties go to
the action listed first in the library.
"""

from __future__ import annotations

import graphlib
import itertools
from collections.abc import Sequence
from dataclasses import dataclass

from missionctl.bt.limits import check_tree
from missionctl.bt.tree import Node
from missionctl.errors import CyclicDependency, UnsatisfiableGoal
from missionctl.spec.model import Action, CapabilityLibrary
from missionctl.spec.schema import did_you_mean

__all__ = ["SynthesisResult", "goal_name", "synthesize"]


@dataclass(frozen=True)
class SynthesisResult:
    """A synthesized tree and the sensed conditions it checks but cannot achieve.

    ``unexpanded`` lists each such condition once, in the order the tree first checks it.
    ``cost`` is the total cost of the chosen achievers of the goal (0 for nothing to do).
    """

    tree: Node
    goal: tuple[str, ...]
    unexpanded: tuple[str, ...]
    cost: float


def goal_name(goal: Sequence[str]) -> str:
    """The name of the Sequence that checks a conjunction: ``"At home and Is landed"``."""
    return " and ".join(goal)


def _where(library: CapabilityLibrary) -> str:
    return f"{library.source}: " if library.source is not None else f"library '{library.name}': "


@dataclass(frozen=True)
class _Missing:
    """A precondition that no action achieves and the library does not declare."""


@dataclass(frozen=True)
class _Blocked:
    """Every achiever of a condition is blocked; the first one (library order) by ``pre``."""

    action: Action
    pre: str


class _Synthesizer:
    """One synthesis run: the library's indexes and the per-condition memo tables."""

    def __init__(self, library: CapabilityLibrary, alternatives: bool) -> None:
        self.library = library
        self.alternatives = alternatives
        self.achievers: dict[str, list[Action]] = {}
        # Preconditions without repeats, once per action (a library may list one twice).
        self.pre: dict[str, tuple[str, ...]] = {
            a.name: tuple(dict.fromkeys(a.pre)) for a in library.actions
        }
        for action in library.actions:
            for post in dict.fromkeys(action.post):
                self.achievers.setdefault(post, []).append(action)
        self.declared = {decl.name for decl in library.conditions}
        self.cost: dict[str, float] = {}
        # Conditions some action achieves (they get a Fallback); the others reached are sensed.
        self.achieved: set[str] = set()
        self.infeasible: dict[str, _Missing | _Blocked] = {}
        self.nodes: dict[str, Node] = {}

    # -- analysis ---------------------------------------------------------------------------

    def dependency_graph(self, goal: Sequence[str]) -> dict[str, list[str]]:
        """Condition -> preconditions of all its achievers, for what the goal can reach."""
        graph: dict[str, list[str]] = {}
        frontier = list(dict.fromkeys(goal))
        while frontier:
            cond = frontier.pop()
            if cond in graph:
                continue
            deps = list(
                dict.fromkeys(p for a in self.achievers.get(cond, ()) for p in self.pre[a.name])
            )
            graph[cond] = deps
            frontier.extend(p for p in deps if p not in graph)
        return graph

    def order(self, goal: Sequence[str]) -> list[str]:
        graph = self.dependency_graph(goal)
        try:
            return list(graphlib.TopologicalSorter(graph).static_order())
        except graphlib.CycleError as exc:
            raise self.cycle_error(list(exc.args[1])) from None

    def cycle_error(self, cycle: list[str]) -> CyclicDependency:
        # graphlib lists each node before the one that depends on it; we print "needs" order.
        cycle = cycle[::-1]
        via = []
        for cond, pre in itertools.pairwise(cycle):
            action = next(a for a in self.achievers[cond] if pre in a.pre)
            via.append(f"'{action.name}'")
        chain = " -> ".join(f"'{c}'" for c in cycle)
        return CyclicDependency(
            f"{_where(self.library)}cyclic dependency: {chain} (through actions {', '.join(via)})"
        )

    def evaluate(self, cond: str) -> None:
        """Cost, ranked feasible achievers and subtree of ``cond``; its preconditions are done."""
        achievers = self.achievers.get(cond)
        if not achievers:
            if cond in self.declared:
                self.cost[cond] = 0.0
                self.nodes[cond] = Node.condition(cond, self.library.condition_primitive(cond))
            else:
                self.infeasible[cond] = _Missing()
            return
        options: list[tuple[float, Action]] = []
        blocked: _Blocked | None = None
        for action in achievers:
            bad = next((p for p in action.pre if p in self.infeasible), None)
            if bad is not None:
                blocked = blocked or _Blocked(action, bad)
                continue
            total = action.cost + sum(self.cost[p] for p in self.pre[action.name])
            options.append((total, action))
        if not options:
            assert blocked is not None
            self.infeasible[cond] = blocked
            return
        # Achievers are listed in library order and the sort is stable: ties keep that order.
        options.sort(key=lambda o: o[0])
        self.achieved.add(cond)
        self.cost[cond] = options[0][0]
        chosen = options if self.alternatives else options[:1]
        self.nodes[cond] = Node.fallback(
            cond,
            Node.condition(cond, self.library.condition_primitive(cond)),
            *(self.body(action) for _, action in chosen),
        )

    def body(self, action: Action) -> Node:
        leaf = Node.action(action.name, action.primitive)
        pre = self.pre[action.name]
        if not pre:
            return leaf
        return Node.sequence(action.name, *(self.nodes[p] for p in pre), leaf)

    # -- errors -----------------------------------------------------------------------------

    def unsatisfiable(self, goal: str) -> UnsatisfiableGoal:
        where = _where(self.library)
        if goal not in self.achievers:
            produced = set(self.achievers)
            sensed = " (it is a sensed condition)" if goal in self.declared else ""
            return UnsatisfiableGoal(
                f"{where}goal '{goal}' is not achieved by any action{sensed}"
                f"{did_you_mean(goal, produced) if not sensed else ''}"
            )
        chain = [f"'{goal}'"]
        cond = goal
        reason = self.infeasible[cond]
        while isinstance(reason, _Blocked):
            chain.append(f"action '{reason.action.name}' needs '{reason.pre}'")
            cond = reason.pre
            reason = self.infeasible[cond]
        return UnsatisfiableGoal(
            f"{where}goal '{goal}' cannot be achieved: {' <- '.join(chain)}; '{cond}' is not "
            "achieved by any action and is not declared in 'conditions'"
        )


def synthesize(
    library: CapabilityLibrary,
    goal: str | Sequence[str],
    *,
    alternatives: bool = False,
    limit: bool = True,
) -> SynthesisResult:
    """Build the behaviour tree that achieves ``goal`` with the actions of ``library``.

    Parameters
    ----------
    library
        The capability library.
    goal
        One condition, or several that must all hold (a conjunction, checked in order by a
        Sequence).
    alternatives
        Keep every feasible achiever of a condition as a further fallback branch, cheapest
        first, instead of only the cheapest.
    limit
        Refuse a tree past :data:`~missionctl.bt.limits.MAX_TREE_NODES` nodes or
        :data:`~missionctl.bt.limits.MAX_TREE_LEVELS` levels. Only code that neither exports nor
        runs the tree (a benchmark of synthesis itself) turns it off.

    Raises
    ------
    UnsatisfiableGoal
        A goal condition no action achieves, or whose every achiever needs, directly or through
        other actions, a condition that is neither achieved nor declared. The message names the
        chain.
    CyclicDependency
        The actions reachable from the goal depend on each other in a cycle, named ``A -> B -> A``.
    TreeTooLarge
        The tree is past a limit; the message names the shared subtree or the chain.

    Examples
    --------
    >>> from missionctl.spec import Action, CapabilityLibrary
    >>> lib = CapabilityLibrary("demo", (Action("Arm", post=("Is armed",)),))
    >>> print(synthesize(lib, "Is armed").tree.children[1].name)
    Arm
    """
    goals = (goal,) if isinstance(goal, str) else tuple(dict.fromkeys(goal))
    if not goals:
        raise UnsatisfiableGoal(f"{_where(library)}the goal is empty; name at least one condition")
    run = _Synthesizer(library, alternatives)
    for cond in run.order(goals):
        run.evaluate(cond)
    for cond in goals:
        if cond not in run.achieved:
            raise run.unsatisfiable(cond)
    parts = [run.nodes[g] for g in goals]
    tree = parts[0] if len(parts) == 1 else Node.sequence(goal_name(goals), *parts)
    if limit:
        check_tree(tree, f"{_where(library)}the tree for goal '{goal_name(goals)}'")
    return SynthesisResult(
        tree=tree,
        goal=goals,
        unexpanded=_unexpanded(tree, run),
        cost=sum(run.cost[g] for g in goals),
    )


def _unexpanded(tree: Node, run: _Synthesizer) -> tuple[str, ...]:
    """Sensed conditions in the tree, first-check order; each shared subtree is visited once."""
    seen: set[int] = set()
    found: dict[str, None] = {}
    stack = [tree]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        if node.type == "Condition" and node.name not in run.achieved:
            found[node.name] = None
        stack.extend(reversed(node.children))
    return tuple(found)
