"""Live progress of a running mission, rendered with rich (to stderr, by the CLI)."""

from __future__ import annotations

import sys
from types import TracebackType
from typing import TYPE_CHECKING

from rich.live import Live
from rich.markup import escape
from rich.table import Table

from missionctl.mission.progress import MissionProgress
from missionctl.mission.result import MissionReport, report_json
from missionctl.report.console import PrintableConsole

if TYPE_CHECKING:
    from missionctl.report.progress import DelayedProgress

__all__ = ["LiveProgress", "print_report", "progress_line", "progress_table"]


def progress_table(snapshot: MissionProgress) -> Table:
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


def progress_line(snapshot: MissionProgress) -> str:
    """The same in one line, for logs when stderr is not a terminal."""
    agents = ", ".join(
        f"{a.name}:{a.state}{'@' + a.task if a.task else ''}" for a in snapshot.agents
    )
    return f"t={snapshot.t_s:.1f}s tasks {snapshot.tasks_done}/{snapshot.tasks_total} {agents}"


class LiveProgress:
    """The progress table, redrawn on stderr while a mission runs (only on a terminal).

    ``update`` takes a snapshot after every step and redraws when ``every_s`` of mission time
    has gone by: rendering every simulated step would dominate a dry run (rich refreshes at 8 Hz).
    When stderr is not a terminal, ``lines_every_s`` writes a :func:`progress_line` that often
    instead (a paced or PX4 run logged to a file). The table appears with the first snapshot,
    when the mission flies; until then ``setup`` (a
    :class:`~missionctl.report.progress.DelayedProgress` of the map and planner set-up) has
    stderr, and the first snapshot stops it.
    """

    def __init__(
        self,
        *,
        every_s: float = 1.0,
        lines_every_s: float | None = None,
        setup: DelayedProgress | None = None,
    ) -> None:
        err = PrintableConsole(stderr=True)
        self._live = (
            Live(console=err, refresh_per_second=8, transient=True) if err.is_terminal else None
        )
        self._every_s = every_s
        self._lines_every_s = lines_every_s
        self._last_s: float | None = None
        self._setup = setup
        self._started = False

    def update(self, snapshot: MissionProgress) -> None:
        if not self._started:
            self._started = True
            if self._setup is not None:
                self._setup.stop()
            if self._live is not None:
                self._live.start()
        if self._live is None:
            # Not a terminal (a log, a pipe): with ``lines_every_s``, one plain line that often.
            if self._lines_every_s is not None and (
                self._last_s is None or snapshot.t_s - self._last_s >= self._lines_every_s
            ):
                self._last_s = snapshot.t_s
                sys.stderr.write(progress_line(snapshot) + "\n")
            return
        if self._last_s is None or snapshot.t_s - self._last_s >= self._every_s:
            self._last_s = snapshot.t_s
            self._live.update(progress_table(snapshot))

    def __enter__(self) -> LiveProgress:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._setup is not None:
            self._setup.stop()
        if self._live is not None and self._started:
            self._live.stop()


def print_report(result: MissionReport, *, as_json: bool) -> None:
    """The paper's tables on stdout, or on stderr with the report JSON on stdout."""
    import sys

    from missionctl.report.console import stderr_console, stdout_console
    from missionctl.report.tables import agent_table, mission_table, task_table

    out = stderr_console() if as_json else stdout_console()
    for table in (mission_table(result), task_table(result), agent_table(result)):
        out.print(table)
    if as_json:
        sys.stdout.write(report_json(result))
