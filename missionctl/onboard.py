"""``missionctl agent``: one agent of a mission, on its own machine, over the Zenoh transport.

It assembles what :class:`~missionctl.mission.agent_run.AgentRun` runs: the agent's own copy of
the map and its own planner, its vehicle (the simulator, or its PX4 over MAVLink at its
``link:``, or an emulated PX4 started here), and the Zenoh transport of ``comms.zenoh``. It sits
above the vehicles and the transports, as :mod:`missionctl.flight` does for ``run``.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from missionctl.errors import MissionError
from missionctl.mission.agent import MissionAgent
from missionctl.mission.agent_run import AgentRun
from missionctl.mission.events import Event, EventLog
from missionctl.mission.safestop import StopControl
from missionctl.mission.vehicle import VehicleBackend
from missionctl.spec.model import Mission, Vec3

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.maps.cache import MapCache

__all__ = ["AgentOptions", "run_agent"]


@dataclass(frozen=True)
class AgentOptions:
    """What ``missionctl agent`` was asked for (see its ``--help``)."""

    mission: Path
    name: str
    px4: bool = False
    emulate: bool = False
    time_scale: float = 1.0
    """With ``--px4 --emulate``: the emulated PX4's time scale (the coordinator's must match)."""
    listen: tuple[str, ...] | None = None
    connect: tuple[str, ...] | None = None
    zenoh_config: Path | None = None
    dt_s: float = 0.2


def _spec(mission: Mission, name: str) -> tuple[int, Any]:
    for i, agent in enumerate(mission.agents):
        if agent.name == name:
            return i, agent
    known = ", ".join(a.name for a in mission.agents)
    where = f"{mission.source}: " if mission.source else ""
    raise MissionError(f"{where}no agent '{name}' in this mission (agents: {known})")


@contextlib.contextmanager
def _vehicle(
    options: AgentOptions, mission: Mission, grid: VoxelMap, log: Callable[[str], None]
) -> Iterator[tuple[VehicleBackend, float | None]]:
    """The agent's vehicle, and the time scale it keeps (None: it follows the coordinator)."""
    index, spec = _spec(mission, options.name)
    if not options.px4:
        from missionctl.dry_run import sim_fleet

        yield sim_fleet(dataclasses.replace(mission, agents=(spec,)), grid)[spec.name], None
        return
    from missionctl.px4_session import px4_session

    # This machine flies one vehicle: the mission with this agent alone, under its own system id.
    alone = dataclasses.replace(
        mission, agents=(dataclasses.replace(spec, system_id=spec.system_id or index + 1),)
    )
    scale = options.time_scale if options.emulate else 1.0
    with px4_session(
        alone,
        emulate=options.emulate,
        voxel_map=grid,
        time_scale=scale,
        on_emulator_error=log,
        on_warning=lambda text: log(f"warning: {text}"),
    ) as session:
        yield session.vehicles[spec.name], scale


def run_agent(
    options: AgentOptions,
    *,
    log: Callable[[str], None] = lambda text: None,
    on_event: Callable[[Event], None] | None = None,
    control: StopControl | None = None,
    cache: MapCache | None = None,
) -> dict[str, Any]:
    """Run one agent until the mission is over (or a stop); its summary
    (:meth:`AgentRun.summary`). ``on_event`` hears every event of the agent's log as it
    happens; ``log`` gets messages for the operator; ``cache`` is the map cache (the map, the
    planner's graph and its fields)."""
    from missionctl.maps import effective_ceiling_m
    from missionctl.maps.loading import load_mission_map
    from missionctl.maps.occupancy import points_blocked
    from missionctl.mission.preflight import (
        check_ceilings,
        check_trees,
        mission_tasks,
        scripted_events,
    )
    from missionctl.planning.cache import make_planner
    from missionctl.spec import load_mission
    from missionctl.transport.zenoh_link import ZenohTransport

    mission = load_mission(options.mission)
    _, spec = _spec(mission, options.name)
    alone = dataclasses.replace(mission, agents=(spec,))
    check_trees(alone, mission_tasks(mission, scripted_events(mission, ())))
    grid = load_mission_map(mission, cache=cache)
    # Its own planner, under its own flight ceiling; the map cache keeps the fields for a restart.
    planner = make_planner(
        grid, mission.map.risk, ceiling_m=effective_ceiling_m(grid, mission.map, spec), cache=cache
    )
    check_ceilings(alone, grid, {spec.name: planner})
    events = EventLog()
    if on_event is not None:
        events.subscribe(on_event)
    control = control or StopControl()

    def is_free(p: Vec3) -> bool:
        return not bool(points_blocked(grid, p)[0])

    with contextlib.ExitStack() as stack:
        vehicle, scale = stack.enter_context(_vehicle(options, mission, grid, log))
        transport = stack.enter_context(
            ZenohTransport.for_mission(
                mission.zenoh,
                mission_name=mission.name,
                party=spec.name,
                agents=[a.name for a in mission.agents],
                listen=options.listen,
                connect=options.connect,
                config_file=options.zenoh_config,
            )
        )
        endpoint = transport.endpoint(spec.name)
        agent = MissionAgent(
            spec,
            vehicle,
            planner,
            endpoint,
            idle_timeout_s=mission.default_behaviour.idle_timeout_s,
            is_free=is_free,
            log=events.append,
        )
        # The cost-to-go fields of the mission's tasks, before joining: the first round's bids
        # then take a lookup each rather than seconds of planning while the coordinator waits.
        agent.bid_lengths_m([t.location_m for t in mission.tasks])
        run = AgentRun(
            agent,
            endpoint,
            heartbeat_timeout_s=mission.auction.heartbeat_timeout_s,
            log=events,
            dt_s=options.dt_s,
            local_time_scale=scale,
            restore_vehicle=not options.px4,
        )
        with control.signals():
            while not run.done:
                if control.count >= 2:
                    vehicle.land()  # a second signal: down where it is, and no waiting
                    run.log.append(run.clock.now_s(), "agent_stopped", action="land_now")
                    break
                if control.count == 1 and run.stop_action is None:
                    run.stop(mission.stop.action, hold_s=mission.stop.hold_s)
                run.step()
                if not run.done:
                    run.sleep()
        summary = run.summary()
        summary["bytes_out"] = dict(transport.bytes_out)
        summary["bytes_in"] = dict(transport.bytes_in)
        return summary
