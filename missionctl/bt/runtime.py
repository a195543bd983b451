"""Execution of a synthesized tree on py_trees, bound to vehicle primitives by name.

Fallbacks become ``py_trees.composites.Selector(memory=False)`` and Sequences
``py_trees.composites.Sequence(memory=False)``: memoryless, so every tick re-checks conditions
from the root, and a world event that falsifies a condition satisfied earlier makes the tree
re-run the action that restores it. py_trees does the ticking; when a higher-priority branch
takes over, py_trees stops the running branch with ``Status.INVALID``, and the Action leaf then
calls its primitive's halt.

This is the only module of :mod:`missionctl.bt` that imports py_trees; building and exporting
trees never does.
"""

from __future__ import annotations

import py_trees
from py_trees.common import Status

from missionctl.bt.primitives import ActionFn, ConditionFn, HaltFn, Outcome, PrimitiveRegistry
from missionctl.bt.tree import Interned, Node, library_primitive
from missionctl.spec.model import CapabilityLibrary

__all__ = ["ActionLeaf", "ConditionLeaf", "SharedSubtree", "TreeRunner", "build_behaviour"]

_STATUS = {Outcome.RUNNING: Status.RUNNING, Outcome.SUCCESS: Status.SUCCESS}
_OUTCOME = {Status.RUNNING: Outcome.RUNNING, Status.SUCCESS: Outcome.SUCCESS}
_LETTER = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R", Status.INVALID: "-"}
#: The same, keyed by the members' ids: an enum's own hash is a Python call, and a snapshot is
#: taken after every tick of every agent.
_LETTER_OF_ID = {id(status): letter for status, letter in _LETTER.items()}


class ConditionLeaf(py_trees.behaviour.Behaviour):
    """Succeeds when the sensed condition holds, fails otherwise; never runs."""

    def __init__(self, name: str, primitive: str, sense: ConditionFn) -> None:
        super().__init__(name=name)
        self.primitive = primitive
        self._sense = sense

    def update(self) -> Status:
        return Status.SUCCESS if self._sense() else Status.FAILURE


class ActionLeaf(py_trees.behaviour.Behaviour):
    """Calls its primitive on every tick while it runs; halts it when pre-empted."""

    def __init__(self, name: str, primitive: str, act: ActionFn, halt: HaltFn | None) -> None:
        super().__init__(name=name)
        self.primitive = primitive
        self._act = act
        self._halt = halt

    def update(self) -> Status:
        return _STATUS.get(self._act(), Status.FAILURE)

    def terminate(self, new_status: Status) -> None:
        # py_trees calls terminate before it updates self.status: RUNNING -> INVALID is a
        # pre-emption by a higher-priority branch, not a normal completion.
        if new_status == Status.INVALID and self.status == Status.RUNNING and self._halt:
            self._halt()


def _leaf_primitive(node: Node, library: CapabilityLibrary | None) -> str:
    if library is None:
        return node.primitive
    return library_primitive(node.type, node.name, library, node.primitive)


class SharedSubtree(py_trees.behaviour.Behaviour):
    """One place where a shared subtree runs: every place ticks the same built subtree.

    A subtree that synthesis shares (a condition needed by several actions) is built once, and
    each place it occurs holds one of these. Ticking it ticks the subtree. Stopping it stops
    the subtree only if this place is the one it is running for: a pre-empted branch does not
    halt an action that another branch has since taken over, as separate copies would not.
    """

    def __init__(self, target: _Target) -> None:
        super().__init__(name=target.root.name)
        self._target = target

    def update(self) -> Status:
        target = self._target
        for _ in target.root.tick():
            pass
        status = target.root.status
        if status == Status.RUNNING:
            target.holder = self
        elif target.holder is self:
            target.holder = None
        return Status(status)

    def terminate(self, new_status: Status) -> None:
        target = self._target
        if new_status == Status.INVALID and target.holder is self:
            target.holder = None
            if target.root.status != Status.INVALID:
                target.root.stop(Status.INVALID)

    def tip(self) -> py_trees.behaviour.Behaviour | None:
        return self._target.root.tip() if self.status != Status.INVALID else None


class _Target:
    """A shared subtree, built once, and the place it is running for (if it runs)."""

    def __init__(self, root: py_trees.behaviour.Behaviour) -> None:
        self.root = root
        self.holder: SharedSubtree | None = None


def build_behaviour(
    node: Node, registry: PrimitiveRegistry, library: CapabilityLibrary | None = None
) -> py_trees.behaviour.Behaviour:
    """A fresh py_trees tree for ``node``, with every leaf bound to ``registry`` now.

    Leaf primitives come from ``library`` when given, else from the nodes. Raises
    :class:`~missionctl.bt.primitives.UnboundPrimitive` for a primitive the registry lacks, so a
    missing binding shows before the first tick. Each distinct subtree is built once: one that
    occurs in several places (see :meth:`~missionctl.bt.tree.Interned.shared`) is run through a
    :class:`SharedSubtree` at each place, so the tree in memory is linear in the library even
    where the tree it denotes is exponentially larger. Built bottom-up, without recursion.
    """
    interned = Interned([node])
    shared = interned.shared(interned.occurrences(node))

    def leaf(current: Node) -> py_trees.behaviour.Behaviour:
        primitive = _leaf_primitive(current, library)
        if current.type == "Condition":
            return ConditionLeaf(current.name, primitive, registry.condition(primitive))
        act, halt = registry.action(primitive)
        return ActionLeaf(current.name, primitive, act, halt)

    if node.is_leaf:
        return leaf(node)
    # Composites bottom-up; a leaf is built at each place it occurs (it may occur in several
    # subtrees that are not shared), a shared subtree once.
    built: dict[int, py_trees.behaviour.Behaviour] = {}
    targets: dict[int, _Target] = {}
    for number, current in enumerate(interned.order):
        if current.is_leaf:
            continue
        children = []
        for child, k in zip(current.children, interned.children[number], strict=True):
            if child.is_leaf:
                children.append(leaf(child))
            else:
                children.append(SharedSubtree(targets[k]) if k in shared else built.pop(k))
        composite = (
            py_trees.composites.Selector
            if current.type == "Fallback"
            else py_trees.composites.Sequence
        )
        built[number] = composite(name=current.name, memory=False, children=children)
        if number in shared:
            targets[number] = _Target(built.pop(number))
    return built[interned.number(node)]


class TreeRunner:
    """Ticks a synthesized tree bound to a vehicle's primitives; what an agent holds.

    Parameters
    ----------
    node
        The tree, for example ``mission_trees(library, "inspect").root``.
    registry
        Primitives of the vehicle backend (and, for a root tree, the agent's ``has_task`` and
        ``idle_timeout_elapsed`` conditions).
    library
        When given, leaf primitives are looked up in it rather than taken from the nodes.
    """

    def __init__(
        self, node: Node, registry: PrimitiveRegistry, library: CapabilityLibrary | None = None
    ) -> None:
        self.node = node
        self.root = build_behaviour(node, registry, library)
        self._tree = py_trees.trees.BehaviourTree(self.root)
        # Pre-order, with each shared subtree's own nodes once, right after its first place.
        self._preorder: list[py_trees.behaviour.Behaviour] = []
        seen: set[int] = set()
        stack = [self.root]
        while stack:
            b = stack.pop()
            self._preorder.append(b)
            below = list(b.children)
            if isinstance(b, SharedSubtree) and id(b._target) not in seen:
                seen.add(id(b._target))
                below.append(b._target.root)
            stack.extend(reversed(below))

    @property
    def preorder(self) -> tuple[str, ...]:
        """The names of the nodes whose statuses :meth:`snapshot` gives, in its order."""
        return tuple(str(b.name) for b in self._preorder)

    def tick(self) -> Outcome:
        """Tick once from the root: SUCCESS when the goal holds, RUNNING, or FAILURE."""
        self._tree.tick()
        return _OUTCOME.get(self.root.status, Outcome.FAILURE)

    def halt(self) -> None:
        """Stop the tree, halting any running action (for example when the mission ends)."""
        if self.root.status != Status.INVALID:
            self.root.stop(Status.INVALID)

    def snapshot(self) -> str:
        """Every node's status after the last tick, one letter per node in pre-order.

        ``S`` success, ``F`` failure, ``R`` running, ``-`` not ticked, in the order of
        :attr:`preorder` (each shared subtree's nodes once, after its first place).
        """
        letter = _LETTER_OF_ID
        return "".join([letter[id(b.status)] for b in self._preorder])

    @property
    def ticks(self) -> int:
        """Ticks so far."""
        return int(self._tree.count)

    @property
    def running_action(self) -> str | None:
        """The name of the action running after the last tick, if any."""
        tip = self.root.tip()
        if isinstance(tip, ActionLeaf) and tip.status == Status.RUNNING:
            return str(tip.name)
        return None
