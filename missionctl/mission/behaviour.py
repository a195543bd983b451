"""The agent's side of the behaviour-tree runtime: bind the library, build the root, tick it.

The trees come from :func:`missionctl.bt.mission_trees.mission_trees` and run on
:class:`missionctl.bt.runtime.TreeRunner` (py_trees, memoryless composites).
"""

from __future__ import annotations

from typing import Protocol

from missionctl.bt.primitives import PrimitiveRegistry
from missionctl.errors import UnboundPrimitive
from missionctl.outcome import Outcome
from missionctl.spec.model import CapabilityLibrary

__all__ = ["TreeRunnerLike", "check_bindings", "make_root_runner", "root_node_names"]


class TreeRunnerLike(Protocol):
    """A ticking tree: ``tick() -> Outcome``, and its statuses (:meth:`TreeRunner.snapshot`)."""

    def tick(self) -> Outcome: ...

    def snapshot(self) -> str: ...


def check_bindings(library: CapabilityLibrary, registry: PrimitiveRegistry, *, agent: str) -> None:
    """Fail early, naming the primitive, when the library uses one this agent does not provide."""
    try:
        for action in library.actions:
            registry.action(action.primitive)
            for cond in (*action.pre, *action.post):
                registry.condition(library.condition_primitive(cond))
    except UnboundPrimitive as exc:
        raise UnboundPrimitive(f"agent '{agent}', library '{library.name}': {exc}") from None


def make_root_runner(
    library: CapabilityLibrary, task_type: str, registry: PrimitiveRegistry
) -> TreeRunnerLike:
    """The root tree of ``library`` for ``task_type``, bound to ``registry``, ready to tick."""
    from missionctl.bt.mission_trees import mission_trees
    from missionctl.bt.runtime import TreeRunner

    return TreeRunner(mission_trees(library, task_type).root, registry, library)


def root_node_names(library: CapabilityLibrary, task_type: str) -> tuple[str, ...]:
    """The names of the root tree's nodes in the order of a heartbeat's ``tree`` letters.

    The same runtime tree an agent ticks, built here with every primitive bound to a stand-in,
    so that the coordinator reads the names from the library alone.
    """
    from missionctl.bt.mission_trees import mission_trees
    from missionctl.bt.runtime import TreeRunner

    registry = PrimitiveRegistry()
    for action in library.actions:
        registry.register_action(action.primitive, _never)
        for cond in (*action.pre, *action.post):
            registry.register_condition(library.condition_primitive(cond), _false)
    for decl in library.conditions:
        registry.register_condition(library.condition_primitive(decl.name), _false)
    for name in ("has_task", "idle_timeout_elapsed"):
        registry.register_condition(name, _false)
    return TreeRunner(mission_trees(library, task_type).root, registry, library).preorder


def _never() -> Outcome:
    return Outcome.FAILURE


def _false() -> bool:
    return False
