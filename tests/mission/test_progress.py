"""Live progress: the mission clock, tasks done out of the total, one row per agent."""

from __future__ import annotations

import pytest

from missionctl.mission import MissionProgress
from missionctl.report import MissionReport
from missionctl.report.live import progress_line
from missionctl.spec import Mission
from tests.mission.conftest import RunFn


def test_progress_follows_the_mission_to_its_report(
    field_mission: Mission, run_field: RunFn, nominal: MissionReport
) -> None:
    snapshots: list[MissionProgress] = []
    report = run_field(field_mission, progress=snapshots.append)
    times = [s.t_s for s in snapshots]
    assert times == sorted(times) and times[-1] == pytest.approx(report.duration_s)
    done = [s.tasks_done for s in snapshots]
    assert done == sorted(done) and done[-1] == snapshots[-1].tasks_total == len(report.tasks)
    last = snapshots[-1]
    assert [a.name for a in last.agents] == [a.name for a in report.agents]
    assert [a.distance_m for a in last.agents] == [a.distance_m for a in report.agents]
    assert {a.state for a in last.agents} == {"landed"} and all(a.task is None for a in last.agents)
    # Somewhere in between, every agent was seen flying to a task it held.
    for name in ("uav1", "uav2", "uav3"):
        assert any(
            a.name == name and a.task and a.state == "to task" for s in snapshots for a in s.agents
        )
    assert progress_line(last).startswith(f"t={report.duration_s:.1f}s tasks 7/7 uav1:landed")
    assert report == nominal  # watching does not change the mission
