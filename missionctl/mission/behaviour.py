"""The agent's side of the behaviour-tree runtime: bind the library, build the root, tick it.

The trees come from :func:`missionctl.bt.mission_trees.mission_trees` and run on
:class:`missionctl.bt.runtime.TreeRunner` (py_trees, memoryless composites).
"""

from __future__ import annotations

from typing import Protocol

from missionctl.bt.primitives import PrimitiveRegistry
from missionctl.errors import Location, SpecError, UnboundPrimitive
from missionctl.mission.primitives import ACTION_PRIMITIVES, CONDITION_PRIMITIVES
from missionctl.outcome import Outcome
from missionctl.spec.loader import locate_fields
from missionctl.spec.model import CapabilityLibrary, Mission
from missionctl.spec.schema import did_you_mean
from missionctl.spec.yamlio import Document, FieldPath, format_path

__all__ = [
    "TreeRunnerLike",
    "check_bindings",
    "check_primitives",
    "library_problems",
    "make_root_runner",
    "primitive_problems",
    "root_node_names",
    "unbound_primitives",
]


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


def unbound_primitives(library: CapabilityLibrary) -> list[tuple[tuple[FieldPath, ...], str]]:
    """The primitives ``library`` uses that no agent provides (neither the dry run nor PX4:
    :data:`~missionctl.mission.primitives.ACTION_PRIMITIVES`), each once, where it is first
    used: (where it may be written, best first; the message, after ``path: ``).

    An action's primitive is written at its ``primitive`` key, or is its name in snake_case; a
    condition's is a declaration's ``primitive``, or the condition's name where an action names it.
    """
    found: list[tuple[tuple[FieldPath, ...], str]] = []
    seen: set[str] = set()
    declared = {decl.name: k for k, decl in enumerate(library.conditions)}
    for i, action in enumerate(library.actions):
        if action.primitive not in ACTION_PRIMITIVES and action.primitive not in seen:
            seen.add(action.primitive)
            found.append(
                (
                    (("actions", i, "primitive"), ("actions", i, "name")),
                    f"action '{action.name}' runs the primitive '{action.primitive}', which "
                    "neither the dry run nor PX4 provides"
                    + _known(action.primitive, ACTION_PRIMITIVES),
                )
            )
        for part in ("pre", "post"):
            for j, condition in enumerate(getattr(action, part)):
                primitive = library.condition_primitive(condition)
                if primitive in CONDITION_PRIMITIVES or primitive in seen:
                    continue
                seen.add(primitive)
                where: tuple[FieldPath, ...] = ((("actions", i, part, j)),)
                if condition in declared:
                    where = (("conditions", declared[condition], "primitive"), *where)
                found.append(
                    (
                        where,
                        f"condition '{condition}' of action '{action.name}' is sensed by the "
                        f"primitive '{primitive}', which neither the dry run nor PX4 provides"
                        f"{_known(primitive, CONDITION_PRIMITIVES)}",
                    )
                )
    return found


def _known(name: str, provided: tuple[str, ...]) -> str:
    """A close name if there is one, else every name there is."""
    return did_you_mean(name, set(provided)) or f" (they provide {', '.join(provided)})"


def primitive_problems(doc: Document, library: CapabilityLibrary) -> list[tuple[Location, str]]:
    """``validate``'s check of a library's primitives, at their lines in ``doc``."""
    problems: list[tuple[Location, str]] = []
    for candidates, message in unbound_primitives(library):
        path = next((p for p in candidates if p in doc.value_marks), candidates[-1])
        problems.append((doc.location(path), f"{format_path(path)}: {message}"))
    return problems


def library_problems(doc: Document, library: CapabilityLibrary) -> list[tuple[Location, str]]:
    """``validate``'s checks of a library that passed its own: its trees can be synthesized
    (:func:`~missionctl.bt.checks.library_tree_problems`), then every primitive they run is
    provided. One kind at a time: a library of 30 diamonds gets the one message that matters."""
    from missionctl.bt.checks import library_tree_problems

    return library_tree_problems(doc, library) or primitive_problems(doc, library)


def check_primitives(mission: Mission) -> None:
    """Raise :class:`~missionctl.errors.SpecError` at the library's lines, as ``validate``
    reports them, when an agent's library uses a primitive no agent provides: before anything
    flies, rather than when the first agent is built."""
    problems: list[tuple[Location, str]] = []
    libraries = {id(a.library): a.library for a in mission.agents}
    for library in libraries.values():
        found = unbound_primitives(library)
        paths = [path for candidates, _ in found for path in candidates]
        marks = iter(
            locate_fields(library.source, paths) if library.source else [None] * len(paths)
        )
        for candidates, message in found:
            located = [(path, next(marks)) for path in candidates]
            path, where = next(((p, w) for p, w in located if w is not None), located[-1])
            if where is None:  # a library built in code
                where = Location(f"library '{library.name}'", 1, 1)
            problems.append((where, f"{format_path(path)}: {message}"))
    if problems:
        raise SpecError(problems)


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
