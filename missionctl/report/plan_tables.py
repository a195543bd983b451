"""Rich tables of a plan (``missionctl plan``): the bid matrix, the awards and a summary line."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rich.markup import escape
from rich.table import Table

if TYPE_CHECKING:
    from missionctl.allocation.plan import PlanResult

__all__ = ["plan_summary", "plan_tables", "print_plan"]


def _cell(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def plan_tables(doc: dict[str, Any], *, queues: bool) -> tuple[Table, Table]:
    """The bid matrix and the awards (or queues) of a plan's JSON document."""
    unit = "s" if doc["bid"] == "time" else "m"
    # The mission's name is text, not rich markup: "[/]" in it would raise, "[blink]" style.
    title = f"{escape(doc['mission'])}: bids ({doc['bid']}, {unit} x cost_scale)"
    # At least as wide as its title, which rich would otherwise wrap over a narrow table.
    costs = Table(title=title, min_width=len(title))
    costs.add_column("agent")
    for task in doc["tasks"]:
        costs.add_column(task, justify="right")
    for agent, row in zip(doc["agents"], doc["costs"], strict=True):
        costs.add_row(agent, *(_cell(c) for c in row))
    awards = Table(title=f"policy {doc['policy']}: " + ("queues" if queues else "awards"))
    awards.add_column("agent")
    awards.add_column("task")
    awards.add_column("cost", justify="right")
    awards.add_column("leg (m)", justify="right")
    for award in doc["awards"]:
        awards.add_row(
            award["agent"], award["task"], _cell(award["cost"]), _cell(award["length_m"])
        )
    return costs, awards


def plan_summary(doc: dict[str, Any]) -> str:
    """One line: the objective, planned distance and makespan, and what stays unassigned."""
    summary = f"objective {doc['objective']['name']} = {_cell(doc['objective']['value'])}"
    if "queues" in doc:
        summary += (
            f"; planned distance {_cell(doc['planned_distance_m'])} m"
            f", makespan {_cell(doc['planned_makespan_s'])} s"
        )
    if doc["unassigned"]:
        summary += f"; unassigned: {', '.join(doc['unassigned'])}"
    return summary


def print_plan(result: PlanResult) -> None:
    """The cost and award tables, then the summary, on stdout."""
    from missionctl.report.console import stdout_console

    doc = result.to_json()
    console = stdout_console()
    for table in plan_tables(doc, queues=result.queues is not None):
        console.print(table)
    console.print(plan_summary(doc))
