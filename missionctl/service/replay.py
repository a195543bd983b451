"""``missionctl report --journal FILE``: a mission's report rebuilt from its journal alone.

The journal's rows (tasks, agents, progress) and events are what the live report is built from,
so the rebuilt report equals the one the server gave at the journal's last commit; after a crash
it is the report as of that commit. No mission file, map or library is read.
"""

from __future__ import annotations

from missionctl.errors import JournalError
from missionctl.mission.events import Event
from missionctl.mission.reporting import credited_tasks, interruption
from missionctl.mission.result import AgentReport, MissionReport, TaskReport
from missionctl.service.journal import Journal

__all__ = ["journal_report"]


def journal_report(journal: Journal) -> MissionReport:
    """The report (as ``run --report`` writes it) of the mission in ``journal``."""
    progress = journal.progress()
    if progress is None:
        raise JournalError(f"{journal.path}: the journal holds no mission state yet")
    rows = journal.tasks()
    holders = {r["id"]: (r["agent"], r["status"]) for r in rows}
    agents = journal.agents()
    events = [
        Event(
            t_s=t_s,
            type=e["type"],
            agent=e.get("agent"),
            task=e.get("task"),
            data=e.get("data", {}),
        )
        for _, t_s, e in journal.events()
    ]
    agent_reports = tuple(
        AgentReport(
            name=name,
            distance_m=float(row["distance_m"]),
            tasks=credited_tasks(name, [(t, f) for t, f in row["finished"]], holders),
            failed=bool(row["failed"]),
        )
        for name, row in agents.items()
    )
    last_resume = max((i for i, e in enumerate(events) if e.type == "resumed"), default=-1)
    stops = [e for e in events[last_resume + 1 :] if e.type == "mission_aborted"]
    meta = journal.meta()
    report = MissionReport(
        duration_s=float(progress["t_s"]),
        total_distance_m=sum(a.distance_m for a in agent_reports),
        distance_to_tasks_m=sum(float(r["to_tasks_m"]) for r in agents.values()),
        rounds=int(progress["rounds"]),
        bytes_exchanged=int(progress["bytes_exchanged"]),
        agents=agent_reports,
        tasks=tuple(
            TaskReport(
                id=r["id"],
                added_s=float(r["added_s"]),
                assigned_s=r["assigned_s"],
                finished_s=r["finished_s"],
                agent=r["agent"],
                location_m=_vec(r["spec"]["location_m"]),
                status=r["status"],
            )
            for r in rows
        ),
        events=tuple(events),
        interrupted=interruption(
            events,
            action=stops[-1].data.get("action") if stops else None,
            reason=stops[-1].data.get("reason") if stops else None,
            settled=bool(meta.get("settled", False)),
        ),
    )
    return report


def _vec(v: list[float]) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))
