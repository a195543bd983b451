"""Cross-reference checks and model building for ``CapabilityLibrary`` documents."""

from __future__ import annotations

from typing import Any

from missionctl.errors import Location
from missionctl.spec.model import DEFAULT_IDLE_GOAL, Action, CapabilityLibrary, ConditionDecl
from missionctl.spec.schema import did_you_mean
from missionctl.spec.yamlio import Document

__all__ = ["build_library", "check_library"]


def _goal(value: Any) -> tuple[str, ...]:
    return (value,) if isinstance(value, str) else tuple(value)


def check_library(doc: Document) -> list[tuple[Location, str]]:
    """Problems beyond the schema: duplicates and conditions nothing produces or declares."""
    data = doc.data
    problems: list[tuple[Location, str]] = []
    actions = data.get("actions", [])
    produced = {c for a in actions for c in a.get("post", [])}
    declared: dict[str, int] = {}
    for i, decl in enumerate(data.get("conditions", [])):
        name = decl["name"]
        if name in declared:
            first = doc.location(("conditions", declared[name], "name")).line
            problems.append(
                (
                    doc.location(("conditions", i, "name")),
                    f"conditions[{i}].name: duplicate condition '{name}' "
                    f"(first declared at line {first})",
                )
            )
        else:
            declared[name] = i
    names: dict[str, int] = {}
    known = produced | set(declared)
    for i, action in enumerate(actions):
        name = action["name"]
        if name in names:
            first = doc.location(("actions", names[name], "name")).line
            problems.append(
                (
                    doc.location(("actions", i, "name")),
                    f"actions[{i}].name: duplicate action '{name}' (first defined at line {first})",
                )
            )
        else:
            names[name] = i
        for j, cond in enumerate(action.get("pre", [])):
            if cond not in known:
                problems.append(
                    (
                        doc.location(("actions", i, "pre", j)),
                        f"actions[{i}].pre[{j}]: condition '{cond}' is not produced by any "
                        f"action nor declared in 'conditions'{did_you_mean(cond, known)}",
                    )
                )
    goals = data.get("goals", {})
    for task_type, goal in goals.get("tasks", {}).items():
        for j, cond in enumerate(_goal(goal)):
            if cond not in produced:
                path: tuple[str | int, ...] = ("goals", "tasks", task_type)
                if not isinstance(goal, str):
                    path = (*path, j)
                problems.append(
                    (
                        doc.location(path),
                        f"goals.tasks.{task_type}: goal '{cond}' is not produced by any "
                        f"action{did_you_mean(cond, produced)}",
                    )
                )
    if "default" in goals:
        goal = goals["default"]
        for j, cond in enumerate(_goal(goal)):
            if cond not in produced:
                dpath: tuple[str | int, ...] = ("goals", "default")
                if not isinstance(goal, str):
                    dpath = (*dpath, j)
                problems.append(
                    (
                        doc.location(dpath),
                        f"goals.default: goal '{cond}' is not produced by any "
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
