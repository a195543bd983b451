"""Cross-reference checks and model building for ``CapabilityLibrary`` documents."""

from __future__ import annotations

from typing import Any

from missionctl.errors import Location
from missionctl.spec.checks import duplicate_problems
from missionctl.spec.model import DEFAULT_IDLE_GOAL, Action, CapabilityLibrary, ConditionDecl
from missionctl.spec.schema import did_you_mean
from missionctl.spec.yamlio import Document

__all__ = ["build_library", "check_library"]


def _goal(value: Any) -> tuple[str, ...]:
    return (value,) if isinstance(value, str) else tuple(value)


def check_library(doc: Document) -> list[tuple[Location, str]]:
    """Problems beyond the schema, in the parts that passed it: duplicates, and conditions
    nothing produces or declares."""
    problems: list[tuple[Location, str]] = []
    actions = doc.items("actions")
    produced = {c for _, a in actions for c in a.get("post", [])}
    declared = {decl["name"] for _, decl in doc.items("conditions")}
    problems += duplicate_problems(doc, "conditions", "name", "condition", verb="declared")
    problems += duplicate_problems(doc, "actions", "name", "action")
    # "Not produced by any action" is only a fact when every action and declaration passed.
    if not (doc.complete("actions") and doc.complete("conditions")):
        return problems
    known = produced | declared
    for i, action in actions:
        for j, cond in enumerate(action.get("pre", [])):
            if cond not in known:
                problems.append(
                    (
                        doc.location(("actions", i, "pre", j)),
                        f"actions[{i}].pre[{j}]: condition '{cond}' is not produced by any "
                        f"action nor declared in 'conditions'{did_you_mean(cond, known)}",
                    )
                )
    goals = doc.section("goals", {})
    checked: list[tuple[tuple[str | int, ...], Any]] = [
        (("goals", "tasks", task_type), goal) for task_type, goal in goals.get("tasks", {}).items()
    ]
    if "default" in goals:
        checked.append((("goals", "default"), goals["default"]))
    for path, goal in checked:
        for j, cond in enumerate(_goal(goal)):
            if cond not in produced:
                where = ".".join(str(p) for p in path)
                problems.append(
                    (
                        doc.location(path if isinstance(goal, str) else (*path, j)),
                        f"{where}: goal '{cond}' is not produced by any "
                        f"action{did_you_mean(cond, produced)}",
                    )
                )
    return problems


def build_library(doc: Document) -> CapabilityLibrary:
    """The typed library of a document that passed its schema and :func:`check_library`."""
    data = doc.data
    actions = tuple(
        Action(
            name=a["name"],
            pre=tuple(a.get("pre", [])),
            post=tuple(a["post"]),
            cost=float(a.get("cost", 1)),
            primitive=a.get("primitive", ""),
        )
        for a in data["actions"]
    )
    conditions = tuple(
        ConditionDecl(name=c["name"], primitive=c.get("primitive", ""))
        for c in data.get("conditions", [])
    )
    goals = data.get("goals", {})
    return CapabilityLibrary(
        name=data["name"],
        actions=actions,
        conditions=conditions,
        task_goals={k: _goal(v) for k, v in goals.get("tasks", {}).items()},
        default_goal=_goal(goals["default"]) if "default" in goals else DEFAULT_IDLE_GOAL,
        source=doc.path.resolve(),
    )
