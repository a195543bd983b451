"""``validate``'s check that a library's trees can be synthesized, as ``run`` and ``synth`` will.

The schema and the cross-reference checks of :mod:`missionctl.spec` cannot see a dependency
cycle, a tree too big to export or too deep to run: synthesis finds those. So that ``validate``
accepts exactly what ``run`` can start, it synthesizes every tree a mission would build from the
library and reports a failure at the goal that asks for the tree.
"""

from __future__ import annotations

from missionctl.bt.synthesis import synthesize
from missionctl.errors import Location, SynthesisError
from missionctl.spec.model import DEFAULT_TASK_GOAL, CapabilityLibrary
from missionctl.spec.yamlio import Document, FieldPath, format_path

__all__ = ["library_tree_problems"]


def library_tree_problems(doc: Document, library: CapabilityLibrary) -> list[tuple[Location, str]]:
    """One located problem per goal of ``library`` whose tree cannot be synthesized.

    The goals are those a mission's agents synthesize: each task type's goal, the default task
    goal (``At goal point``, for task types the library does not name), and the default
    behaviour. A goal some condition of which no action produces is left to the checks that
    say so (a library alone need not return home).
    """
    goals: dict[tuple[str, ...], FieldPath] = {}
    for task_type, goal in library.task_goals.items():
        goals.setdefault(goal, ("goals", "tasks", task_type))
    goals.setdefault(DEFAULT_TASK_GOAL, ("actions",))
    goals.setdefault(library.default_goal, ("goals", "default"))
    problems: list[tuple[Location, str]] = []
    prefix = f"{library.source}: "
    for goal, path in goals.items():
        if not set(goal) <= library.produced_conditions:
            continue
        try:
            synthesize(library, goal)
        except SynthesisError as exc:
            message = str(exc).removeprefix(prefix)
            problems.append((doc.location(path), f"{format_path(path)}: {message}"))
    return problems
