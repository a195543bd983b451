"""Result tables like the reference paper's: one for the mission, one per task, one per agent."""

from __future__ import annotations

from rich.markup import escape
from rich.table import Table

from missionctl.report.model import MissionReport

__all__ = ["agent_table", "mission_table", "task_table"]


def _f(value: float | None, digits: int = 1) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def mission_table(report: MissionReport, *, title: str = "Mission") -> Table:
    """Duration, distance to the tasks, total distance (with the return home), agents, tasks."""
    table = Table(title=title)
    for col in ("Duration [s]", "Distance to tasks [m]", "Total distance [m]", "Agents", "Tasks"):
        table.add_column(escape(col), justify="right")
    done = sum(1 for t in report.tasks if t.finished_s is not None)
    table.add_row(
        _f(report.duration_s),
        _f(report.distance_to_tasks_m),
        _f(report.total_distance_m),
        str(len(report.agents)),
        f"{done}/{len(report.tasks)}",
    )
    return table


def task_table(report: MissionReport, *, title: str = "Tasks") -> Table:
    """Per task: added, finished and execution time [s], and the agent that did it."""
    table = Table(title=title)
    table.add_column("Task")
    for col in ("Added [s]", "Finished [s]", "Execution [s]"):
        table.add_column(escape(col), justify="right")
    table.add_column("Agent")
    table.add_column("Status")
    for t in report.tasks:
        table.add_row(
            t.id, _f(t.added_s), _f(t.finished_s), _f(t.execution_s), t.agent or "—", t.status
        )
    return table


def agent_table(report: MissionReport, *, title: str = "Agents") -> Table:
    """Per agent: distance flown, tasks finished, and whether it failed."""
    table = Table(title=title)
    table.add_column("Agent")
    table.add_column(escape("Distance [m]"), justify="right")
    table.add_column("Tasks")
    table.add_column("Failed")
    for a in report.agents:
        table.add_row(a.name, _f(a.distance_m), " ".join(a.tasks) or "—", "yes" if a.failed else "")
    return table
