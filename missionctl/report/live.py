"""Live progress of a running mission, rendered with rich (to stderr, by the CLI)."""

from __future__ import annotations

from typing import Any

from rich.markup import escape
from rich.table import Table

__all__ = ["progress_line", "progress_table"]


def progress_table(snapshot: Any) -> Table:
    """Mission clock, tasks done out of the total, and one row per agent.

    ``snapshot`` is a :class:`missionctl.mission.MissionProgress`.
    """
    table = Table(
        title=f"t = {snapshot.t_s:7.1f} s   tasks {snapshot.tasks_done}/{snapshot.tasks_total}",
        title_justify="left",
    )
    table.add_column("Agent")
    table.add_column("State")
    table.add_column("Task")
    table.add_column(escape("Distance [m]"), justify="right")
    for a in snapshot.agents:
        table.add_row(a.name, a.state, a.task or "—", f"{a.distance_m:.1f}")
    return table


def progress_line(snapshot: Any) -> str:
    """The same in one line, for logs when stderr is not a terminal."""
    agents = ", ".join(
        f"{a.name}:{a.state}{'@' + a.task if a.task else ''}" for a in snapshot.agents
    )
    return f"t={snapshot.t_s:.1f}s tasks {snapshot.tasks_done}/{snapshot.tasks_total} {agents}"
