"""Mission time counts from the first step, whatever the clock underneath read before."""

from __future__ import annotations

import pytest

from missionctl.dry_run import run_mission
from missionctl.maps import VoxelMap
from missionctl.mission import AddTask, MissionClock, PacedClock, VirtualClock
from missionctl.planning import Planner
from missionctl.spec import Mission, Task
from missionctl.vehicles.sim import SimVehicle


class _LateClock(VirtualClock):
    """A rehearsal's clock: 109 s went by starting emulators and connecting before the loop."""

    def __init__(self) -> None:
        super().__init__(start_s=109.0)


def test_scripted_events_fire_at_their_mission_times_on_a_clock_that_started_early(
    field_mission: Mission, field_map: VoxelMap, field_planner: Planner
) -> None:
    vehicles = {
        a.name: SimVehicle(a.name, start_m=a.start_m, grid=field_map, speed_mps=a.speed_mps)
        for a in field_mission.agents
    }
    extra = AddTask(30.0, Task(id="X1", location_m=(30.0, 30.0, 2.0), dwell_s=5.0))
    report = run_mission(
        field_mission,
        vehicles=vehicles,
        clock=_LateClock(),
        voxel_map=field_map,
        planner=field_planner,
        operator_events=[extra],
    )
    first = report.events[0]
    assert first.t_s == 0.0
    added = {e.task: e.t_s for e in report.events if e.type == "task_added"}
    assert added["X1"] == 30.0 and added["T7"] == 116.0
    assert report.duration_s < 400.0


def test_a_mission_clock_is_an_offset_view_of_its_base() -> None:
    base = VirtualClock(start_s=50.0)
    clock = MissionClock(base)
    assert clock.now_s() == 0.0 and not clock.started
    clock.start()
    base.sleep_until(52.5)
    assert clock.now_s() == 2.5
    clock.sleep_until(4.0)
    assert base.now_s() == 54.0 and clock.now_s() == 4.0


class _Wall:
    """The wall clock of the clock module, moved by the test: no real time passes."""

    def __init__(self) -> None:
        self.now_s = 0.0
        self.slept: list[float] = []

    def monotonic(self) -> float:
        return self.now_s

    def sleep(self, seconds: float) -> None:
        self.slept.append(round(seconds, 9))
        self.now_s += seconds


def test_a_paced_clock_keeps_its_pace_and_does_not_race_through_a_wait(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from missionctl.mission import clock as clock_module

    wall = _Wall()
    monkeypatch.setattr(clock_module, "time", wall)
    clock = PacedClock(20.0)
    clock.sleep_until(2.0)  # 2 mission seconds: 0.1 s of wall at 20x
    assert wall.slept == [0.1]
    wall.now_s += 10.0  # ten seconds waiting for the operator to start the mission
    wall.slept.clear()
    for k in range(1, 11):
        clock.sleep_until(2.0 + 2.0 * k)
    # The step after the wait moves the pace on, minus max_lag_s (0.25 s, 5 mission seconds
    # made up); the 18 mission seconds after it take 0.9 s of wall less those 0.25 s. Racing
    # through the wait would have slept not at all.
    assert sum(wall.slept) == pytest.approx(0.9 - 0.25)
    assert wall.slept[-1] == pytest.approx(0.1)
    wall.now_s += 0.1  # a short stall is made up: the next 0.2 s of pace take 0.1 s
    wall.slept.clear()
    clock.sleep_until(26.0)
    assert wall.slept == [pytest.approx(0.1)]
