"""``fly``: one mission flown the way ``missionctl run`` asks, in the simulator or on PX4.

It sits above both ways of flying (:mod:`missionctl.dry_run` and :mod:`missionctl.px4_session`),
so that a caller (the CLI, a script) names the way and gets the report.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

from missionctl.dry_run import run_mission
from missionctl.errors import MissionError
from missionctl.mavlink.modes import Profile
from missionctl.mission.events import OperatorEvent
from missionctl.mission.progress import MissionProgress
from missionctl.mission.result import MissionReport
from missionctl.mission.safestop import SafeStop
from missionctl.spec.model import Fault, Mission

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.maps.cache import MapCache
    from missionctl.maps.progress import Report

__all__ = ["fly"]


def fly(
    mission: Mission,
    voxel_map: VoxelMap,
    *,
    policy: str | None = None,
    faults: Sequence[Fault] = (),
    operator_events: Sequence[OperatorEvent] = (),
    realtime: bool = False,
    px4: bool = False,
    emulate: bool = False,
    time_scale: float = 1.0,
    profile: Profile = "gps-denied",
    accept_failsafe: bool = False,
    progress: Callable[[MissionProgress], None] | None = None,
    on_emulator_error: Callable[[str], None] | None = None,
    on_warning: Callable[[str], None] | None = None,
    stop: SafeStop | None = None,
    cache: MapCache | None = None,
    report: Report | None = None,
    log_bids: bool = False,
) -> MissionReport:
    """Fly ``mission`` to its end: a dry run, or on the agents' PX4s (``emulate``: emulated ones
    on loopback, ``time_scale`` times faster than real time; ``profile``, ``accept_failsafe``,
    ``on_emulator_error`` and ``on_warning`` are :func:`missionctl.px4_session.px4_session`'s;
    ``stop`` is :func:`missionctl.dry_run.run_mission`'s safe stop; ``log_bids`` keeps every
    agent's bids in the event log). ``cache`` and ``report`` are
    :class:`~missionctl.mission.MissionRun`'s: where the planner graphs are kept, and the set-up's
    progress."""
    if emulate and not px4:
        raise MissionError("--emulate needs --px4")
    if not px4:
        return run_mission(
            mission,
            realtime=realtime,
            policy=policy,
            faults=faults,
            operator_events=operator_events,
            progress=progress,
            voxel_map=voxel_map,
            stop=stop,
            cache=cache,
            report=report,
            log_bids=log_bids,
        )
    from missionctl.px4_session import px4_session

    with px4_session(
        mission,
        emulate=emulate,
        voxel_map=voxel_map,
        time_scale=time_scale if emulate else 1.0,
        on_emulator_error=on_emulator_error,
        profile=profile,
        on_warning=on_warning,
        accept_failsafe=accept_failsafe,
    ) as session:
        return run_mission(
            session.mission,
            vehicles=session.vehicles,
            clock=session.clock,
            policy=policy,
            faults=faults,
            operator_events=operator_events,
            progress=progress,
            voxel_map=voxel_map,
            stop=stop,
            cache=cache,
            report=report,
            log_bids=log_bids,
        )
