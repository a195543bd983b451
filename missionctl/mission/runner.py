"""``run_mission``: a mission run to its end on a :class:`MissionRun`."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

from missionctl.mission.clock import Clock, PacedClock
from missionctl.mission.events import OperatorEvent
from missionctl.mission.progress import AgentProgress, MissionProgress
from missionctl.mission.session import MissionRun, load_mission_map
from missionctl.report.model import MissionReport
from missionctl.spec.model import Fault, Mission
from missionctl.vehicles.base import VehicleBackend

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.planning import Planner

__all__ = ["AgentProgress", "MissionProgress", "MissionRun", "load_mission_map", "run_mission"]


def run_mission(
    mission: Mission,
    *,
    policy: str | None = None,
    faults: Sequence[Fault] = (),
    operator_events: Sequence[OperatorEvent] = (),
    realtime: bool = False,
    progress: Callable[[MissionProgress], None] | None = None,
    vehicles: Mapping[str, VehicleBackend] | None = None,
    clock: Clock | None = None,
    voxel_map: VoxelMap | None = None,
    planner: Planner | None = None,
    dt_s: float = 0.2,
    max_duration_s: float = 3600.0,
) -> MissionReport:
    """Run ``mission`` to its end and return the report.

    The parameters are those of :class:`MissionRun`, and:

    realtime:
        Pace the dry run to wall time (a :class:`PacedClock`), unless ``clock`` is given.
    progress:
        Called with a :class:`MissionProgress` after every step.
    """
    if realtime and clock is None and vehicles is None:
        clock = PacedClock(1.0)
    run = MissionRun(
        mission,
        policy=policy,
        faults=faults,
        operator_events=operator_events,
        vehicles=vehicles,
        clock=clock,
        voxel_map=voxel_map,
        planner=planner,
        dt_s=dt_s,
        max_duration_s=max_duration_s,
    )
    while True:
        run.step()
        if progress is not None:
            progress(run.progress())
        if run.done:
            return run.report()
        run.advance()
