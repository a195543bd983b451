"""A mission in the dry-run simulator: :class:`MissionRun` with a ``SimVehicle`` per agent.

The mission layer drives vehicles only through :class:`~missionctl.mission.vehicle.VehicleBackend`;
this module, above both the mission and the vehicles, supplies the simulated ones::

    from missionctl.dry_run import run_mission
    report = run_mission(mission, policy="bundle", faults=[...], operator_events=[...])

:func:`dry_run` gives the :class:`MissionRun` itself, to step it from outside (``serve``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from missionctl.errors import MissionError, MissionStopped
from missionctl.mission.clock import Clock, PacedClock, VirtualClock
from missionctl.mission.progress import MissionProgress
from missionctl.mission.result import MissionReport
from missionctl.mission.safestop import SafeStop
from missionctl.mission.session import MissionRun
from missionctl.mission.vehicle import VehicleBackend
from missionctl.spec.model import Mission
from missionctl.vehicles.sim import SimVehicle

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap

__all__ = ["dry_run", "run_mission", "sim_fleet"]


def sim_fleet(mission: Mission, grid: VoxelMap) -> dict[str, VehicleBackend]:
    """A ``SimVehicle`` per agent, at its start, with its speeds, held to its flight ceiling
    (the ceiling its planner plans under, :func:`missionctl.maps.effective_ceiling_m`)."""
    from missionctl.maps.ceiling import effective_ceiling_m

    return {
        a.name: SimVehicle(
            a.name,
            start_m=a.start_m,
            grid=grid,
            speed_mps=a.speed_mps,
            vertical_speed_mps=a.vertical_speed_mps,
            ceiling_m=effective_ceiling_m(grid, mission.map, a),
        )
        for a in mission.agents
    }


def dry_run(
    mission: Mission,
    *,
    voxel_map: VoxelMap | None = None,
    clock: Clock | None = None,
    **kwargs: Any,
) -> MissionRun:
    """The mission on simulated vehicles, on ``clock`` (default a :class:`VirtualClock`).

    The other keyword arguments are :class:`MissionRun`'s.
    """
    return MissionRun(
        mission,
        vehicles=lambda grid: sim_fleet(mission, grid),
        voxel_map=voxel_map,
        clock=clock if clock is not None else VirtualClock(),
        **kwargs,
    )


def run_mission(
    mission: Mission,
    *,
    vehicles: Mapping[str, VehicleBackend] | None = None,
    realtime: bool = False,
    progress: Callable[[MissionProgress], None] | None = None,
    stop: SafeStop | None = None,
    **kwargs: Any,
) -> MissionReport:
    """Run ``mission`` to its end and return the report.

    Without ``vehicles``, in the simulator (:func:`dry_run`); ``realtime`` paces it to wall time.
    With ``vehicles`` (connected and ready, for example a PX4 session's), on them. ``progress``
    is called with a :class:`MissionProgress` after every step. ``stop`` is the safe stop
    (:mod:`missionctl.mission.safestop`): a signal it counts stops the mission and the report
    is marked ``interrupted``; an error in flight brings the agents down and raises
    :class:`~missionctl.errors.MissionStopped` with the report. The other keyword arguments
    are :class:`MissionRun`'s.
    """
    if vehicles is None:
        if realtime and kwargs.get("clock") is None:
            kwargs["clock"] = PacedClock(1.0)
        run = dry_run(mission, **kwargs)
    else:
        run = MissionRun(mission, vehicles=vehicles, **kwargs)
    try:
        while True:
            if stop is not None and stop.check(run):
                break
            try:
                run.step()
            except MissionError as exc:
                if stop is None:
                    raise
                stop.failed(run, exc)
            if progress is not None:
                progress(run.progress())
            if run.done:
                break
            run.advance()
    except MissionError as exc:
        if stop is None:
            raise
        raise MissionStopped(str(stop.error or exc), run.report()) from None
    if stop is not None and stop.error is not None:
        raise MissionStopped(str(stop.error), run.report())
    return run.report()
