"""Tables of a served mission as the API gives it (``missionctl status`` and ``task list``)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from rich.markup import escape
from rich.table import Table

__all__ = ["agents_table", "mission_line", "tasks_table"]


def _f(value: float | None, digits: int = 1) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def _xyz(p: Sequence[float]) -> str:
    return ", ".join(f"{c:.1f}" for c in p)


def mission_line(mission: Mapping[str, Any]) -> str:
    """``field_demo: running at 123.4 s, policy reactive, 12 rounds; tasks 3 finished, ...``"""
    counts = ", ".join(f"{n} {status}" for status, n in sorted(mission["tasks"].items())) or "none"
    return (
        f"{mission['name']}: {mission['state']} at {mission['t_s']:.1f} s, policy "
        f"{mission['policy']}, {mission['rounds']} rounds; tasks: {counts}"
    )


def tasks_table(tasks: Sequence[Mapping[str, Any]]) -> Table:
    table = Table(title="Tasks")
    for col in (
        "Task",
        "Status",
        "Agent",
        "Location [m]",
        "Dwell [s]",
        "Added [s]",
        "Finished [s]",
    ):
        table.add_column(escape(col))
    for t in tasks:
        table.add_row(
            escape(t["id"]),
            t["status"],
            escape(t["agent"] or "—"),
            _xyz(t["location_m"]),
            _f(t["dwell_s"]),
            _f(t["added_s"]),
            _f(t["finished_s"]),
        )
    return table


def agents_table(agents: Sequence[Mapping[str, Any]]) -> Table:
    table = Table(title="Agents")
    for col in (
        "Agent",
        "State",
        "Task",
        "Queue",
        "Position [m]",
        "Link",
        "Heard [s]",
        "Flown [m]",
    ):
        table.add_column(escape(col))
    for a in agents:
        link = "lost" if a["lost"] else ("up" if a["link"] else "down")
        table.add_row(
            escape(a["name"]),
            escape(a["state"] + (f" ({a['command']})" if a["command"] else "")),
            escape(a["executing"] or "—"),
            escape(", ".join(a["queue"]) or "—"),
            _xyz(a["position_m"]),
            link,
            _f(a["last_heard_s"]),
            _f(a["distance_m"]),
        )
    return table
