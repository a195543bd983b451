"""``run_mission``: the mission loop, the same for a dry run and for PX4.

Each step at mission time t:

1. scripted events due by t: operator adds and cancels, agent failures;
2. the radio state of every agent (mesh range, loss windows), logged when it changes;
3. every agent ticks its root tree (and sends its reports to its outbox);
4. the coordinator reads what reached it, detects lost agents, reallocates, holds a round if due
   (awards are delivered at once to agents whose link is up);
5. the clock moves: a :class:`VirtualClock` is advanced by ``dt_s`` and every vehicle that has an
   ``advance`` method (``SimVehicle``) integrates over it; on a :class:`WallClock` the loop sleeps
   until the next step and the vehicles move by themselves.

The mission ends when every task is closed (finished, cancelled or assumed done), no operator
event is pending, and every agent that has not failed is landed at home with nothing to do.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from missionctl.errors import MissionError
from missionctl.mission.agent import MissionAgent
from missionctl.mission.bidding import FleetOracle
from missionctl.mission.clock import Clock, VirtualClock, WallClock
from missionctl.mission.comms import Comms
from missionctl.mission.coordinator import Coordinator
from missionctl.mission.events import AddTask, CancelTask, EventLog, OperatorEvent
from missionctl.mission.preflight import (
    check_faults,
    check_points,
    check_reachable,
    mission_tasks,
    scripted_events,
)
from missionctl.mission.reporting import Tracker, build_report
from missionctl.report.model import MissionReport
from missionctl.spec.model import Fault, Mission, Vec3
from missionctl.vehicles.base import VehicleBackend

__all__ = ["AgentProgress", "MissionProgress", "MissionRun", "load_mission_map", "run_mission"]


@dataclass(frozen=True)
class AgentProgress:
    """One agent in a progress snapshot."""

    name: str
    state: str
    task: str | None
    distance_m: float


@dataclass(frozen=True)
class MissionProgress:
    """What live progress shows: mission clock, tasks done out of the total, every agent."""

    t_s: float
    tasks_done: int
    tasks_total: int
    agents: tuple[AgentProgress, ...]


def _make_planner(mission: Mission, voxel_map: Any) -> Any:
    from missionctl.planning import Planner

    return Planner(voxel_map, mission.map.risk)


def load_mission_map(mission: Mission) -> Any:
    """The mission's voxel map, loaded as ``missionctl plan`` loads it.

    Relative files are read from the mission's folder, and an imported mesh or point cloud is
    flood-filled from the agents' start positions, so run and plan see the same free space.
    """
    from missionctl.maps import load_map

    base = mission.source.parent if mission.source is not None else None
    return load_map(mission.map, base, free_seeds_m=[a.start_m for a in mission.agents])


def run_mission(
    mission: Mission,
    *,
    policy: str | None = None,
    seed: int = 0,
    faults: Sequence[Fault] = (),
    operator_events: Sequence[OperatorEvent] = (),
    realtime: bool = False,
    progress: Callable[[MissionProgress], None] | None = None,
    vehicles: Mapping[str, VehicleBackend] | None = None,
    clock: Clock | None = None,
    voxel_map: Any = None,
    planner: Any = None,
    dt_s: float = 0.2,
    max_duration_s: float = 3600.0,
) -> MissionReport:
    """Run ``mission`` to its end and return the report.

    Parameters
    ----------
    mission:
        The loaded mission.
    policy:
        Override of ``auction.policy`` (``reactive``, ``bundle``, ...).
    seed:
        Accepted for the ``--seed`` contract and currently ignored: nothing in a run draws random
        numbers (simulated motion is exact, every allocation policy is deterministic, and a
        generated map takes its seed from ``map.generator.seed``), so every seed gives the same
        report, byte for byte.
    faults:
        Extra scripted faults (``--fail``, ``--comm-loss``), added to ``mission.faults``.
    operator_events:
        Extra :class:`AddTask` / :class:`CancelTask` events, added to those of the mission.
    realtime:
        On the virtual clock, pace the dry run to wall time.
    progress:
        Called with a :class:`MissionProgress` after every step.
    vehicles:
        Vehicle backends by agent name (for example ``Px4Vehicle`` objects); default: a
        ``SimVehicle`` per agent. With injected vehicles and no ``clock``, a :class:`WallClock`.
    clock:
        The mission clock; default :class:`VirtualClock` (or :class:`WallClock`, see above).
    voxel_map, planner:
        Reuse an already loaded map / planner (benchmarks); by default loaded from the mission.
    dt_s:
        Step of the loop [s of mission time].
    max_duration_s:
        Guard: raise :class:`MissionError` if the mission has not ended by then.
    """
    del seed  # see the docstring: no randomness to seed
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
    wall0 = time.monotonic()
    while True:
        run.step()
        if progress is not None:
            progress(run.progress())
        if run.done:
            break
        run.advance()
        if realtime and isinstance(run.clock, VirtualClock):
            delay = run.clock.now_s() - (time.monotonic() - wall0)
            if delay > 0:
                time.sleep(delay)
    return run.report()


class MissionRun:
    """One mission, stepped from outside: :meth:`step`, then :meth:`advance`, until :attr:`done`.

    ``run_mission`` loops over it; ``missionctl serve`` steps it from its own thread, paced by
    the wall clock, and calls the operator methods (``add_task``, ...) between steps. The
    parameters are those of :func:`run_mission`.
    """

    def __init__(
        self,
        mission: Mission,
        *,
        policy: str | None = None,
        faults: Sequence[Fault] = (),
        operator_events: Sequence[OperatorEvent] = (),
        vehicles: Mapping[str, VehicleBackend] | None = None,
        clock: Clock | None = None,
        voxel_map: Any = None,
        planner: Any = None,
        dt_s: float = 0.2,
        max_duration_s: float = 3600.0,
    ) -> None:
        self.mission = mission
        self.dt_s = dt_s
        self.max_duration_s = max_duration_s
        all_faults = (*mission.faults, *faults)
        check_faults(mission, all_faults)
        self.pending = scripted_events(mission, operator_events)
        settings = (
            mission.auction
            if policy is None
            else dataclasses.replace(mission.auction, policy=policy)
        )
        self.settings = settings
        from missionctl.allocation.policy import make_policy

        alloc_policy = make_policy(settings)
        grid = voxel_map if voxel_map is not None else load_mission_map(mission)
        self.grid = grid
        self.planner = planner if planner is not None else _make_planner(mission, grid)
        tasks = mission_tasks(mission, self.pending)
        check_points(mission, tasks, grid)
        check_reachable(mission, tasks, self.planner)
        self.fleet = _fleet(mission, grid, vehicles)
        self.log = EventLog()
        windows: dict[str, list[tuple[float, float]]] = {}
        for f in all_faults:
            if f.comm_loss_s is not None:
                windows.setdefault(f.agent, []).append(f.comm_loss_s)
        self._fail_at = sorted(
            (f.fail_at_s, f.agent) for f in all_faults if f.fail_at_s is not None
        )
        self.comms = Comms(mission.comms_nodes, windows)

        def is_free(p: Vec3) -> bool:
            from missionctl.vehicles.sim.occupancy import points_blocked

            return not bool(points_blocked(grid, p)[0])

        self.agents = {
            a.name: MissionAgent(
                a,
                self.fleet[a.name],
                self.planner,
                idle_timeout_s=mission.default_behaviour.idle_timeout_s,
                is_free=is_free,
                log=self.log.append,
            )
            for a in mission.agents
        }
        self.link: dict[str, bool] = {name: True for name in self.agents}
        self.coordinator = Coordinator(
            settings,
            self.agents,
            policy=alloc_policy,
            oracle=FleetOracle(self.agents, self.planner),
            comms=self.comms,
            link_up=lambda name: self.link[name],
            log=self.log,
        )
        for t in mission.tasks:
            if t.added_at_s <= 0:
                self.coordinator.add_task(t, 0.0)
        self.tracker = Tracker(self.agents)
        if clock is None:
            # Made here, after the checks and the set-up, so that a wall clock starts at t = 0
            # with the mission rather than seconds earlier with the map and the cost-to-go fields.
            clock = VirtualClock() if vehicles is None else WallClock()
        self.clock: Clock = clock
        self.done = False

    def now_s(self) -> float:
        return self.clock.now_s()

    def step(self) -> None:
        """One step at the clock's time: events due, radio, agents, coordinator, end check.

        Raises :class:`MissionError` when the mission cannot end (the duration guard, or every
        agent failed with tasks left).
        """
        now = self.clock.now_s()
        coordinator, agents, pending = self.coordinator, self.agents, self.pending
        while pending and pending[0].at_s <= now + 1e-9:
            event = pending.pop(0)
            if isinstance(event, AddTask):
                coordinator.add_task(event.task, now)
            else:
                coordinator.cancel_task(event.task_id, now)
        while self._fail_at and self._fail_at[0][0] <= now + 1e-9:
            _, who = self._fail_at.pop(0)
            agents[who].fail(now, "scripted")
        for name, agent in agents.items():
            up = not agent.failed and self.comms.in_contact(name, agent.position_m(), now)
            if up != self.link[name] and not agent.failed:
                self.log.append(now, "comm_restored" if up else "comm_lost", agent=name)
            self.link[name] = up
            agent.in_contact = up
        for agent in agents.values():
            agent.step(now)
        coordinator.step(now)
        self.tracker.record(now)
        if (
            not pending
            and coordinator.all_closed
            and all(a.failed or a.at_rest_home() for a in agents.values())
        ):
            self.done = True
            return
        if now >= self.max_duration_s:
            raise MissionError(_timeout_message(now, coordinator, agents))
        if all(a.failed for a in agents.values()):
            # Nobody is left to fly: once the coordinator has had its heartbeat timeout to
            # conclude (assume_done closes the tasks in execution), an open task that no pending
            # cancel will close stays open forever.
            last_s = max(e.t_s for e in self.log.of_type("agent_failed"))
            cancels = {e.task_id for e in pending if isinstance(e, CancelTask)}
            stuck = [
                f"{r.task.id} ({r.status})"
                for r in coordinator.tasks.values()
                if not r.closed and r.task.id not in cancels
            ]
            if stuck and now >= last_s + self.settings.heartbeat_timeout_s + self.dt_s:
                raise MissionError(
                    f"every agent has failed (the last at {last_s:g} s); tasks that cannot be "
                    "done: " + ", ".join(stuck)
                )

    def advance(self) -> None:
        """Move time on by one step: a virtual clock and the simulated vehicles by ``dt_s``; on
        any other clock, sleep until the next step (the vehicles move by themselves)."""
        _advance(self.clock, self.fleet, self.dt_s)

    def progress(self) -> MissionProgress:
        return _snapshot(self.clock.now_s(), self.coordinator, self.agents, self.tracker)

    def report(self) -> MissionReport:
        return build_report(
            duration_s=self.clock.now_s(),
            mission=self.mission,
            coordinator=self.coordinator,
            agents=self.agents,
            tracker=self.tracker,
            log=self.log,
        )


def _fleet(
    mission: Mission, grid: Any, vehicles: Mapping[str, VehicleBackend] | None
) -> dict[str, VehicleBackend]:
    from missionctl.vehicles.sim import SimVehicle

    fleet: dict[str, VehicleBackend] = {}
    for a in mission.agents:
        if vehicles is not None:
            if a.name not in vehicles:
                raise MissionError(f"no vehicle backend given for agent '{a.name}'")
            fleet[a.name] = vehicles[a.name]
        else:
            fleet[a.name] = SimVehicle(
                a.name,
                start_m=a.start_m,
                grid=grid,
                speed_mps=a.speed_mps,
                vertical_speed_mps=a.vertical_speed_mps,
            )
    return fleet


def _advance(clock: Clock, fleet: Mapping[str, VehicleBackend], dt_s: float) -> None:
    if isinstance(clock, VirtualClock):
        for vehicle in fleet.values():
            advance = getattr(vehicle, "advance", None)
            if advance is not None:
                advance(dt_s)
        clock.advance(dt_s)
    elif isinstance(clock, WallClock):
        clock.sleep_until(clock.now_s() + dt_s)
    else:
        time.sleep(dt_s)


def _snapshot(
    now_s: float, coordinator: Coordinator, agents: Mapping[str, MissionAgent], tracker: Tracker
) -> MissionProgress:
    recs = coordinator.tasks.values()
    return MissionProgress(
        t_s=now_s,
        tasks_done=sum(1 for r in recs if r.closed),
        tasks_total=len(coordinator.tasks),
        agents=tuple(
            AgentProgress(
                name=n,
                state=a.state() if a.in_contact or a.failed else a.state() + " (no link)",
                task=None if a.task is None else a.task.id,
                distance_m=tracker.distance_m(n),
            )
            for n, a in agents.items()
        ),
    )


def _timeout_message(
    now_s: float, coordinator: Coordinator, agents: Mapping[str, MissionAgent]
) -> str:
    open_tasks = [f"{r.task.id} ({r.status})" for r in coordinator.tasks.values() if not r.closed]
    away = [n for n, a in agents.items() if not a.failed and not a.at_rest_home()]
    parts = [f"mission did not end within {now_s:.0f} s of mission time"]
    if open_tasks:
        parts.append("tasks not done: " + ", ".join(open_tasks))
        unreachable = [
            r.task.id
            for r in coordinator.tasks.values()
            if not r.closed
            and not any(
                math.isfinite(a.bid_lengths_m([r.task.location_m])[0])
                for a in agents.values()
                if not a.failed
            )
        ]
        if unreachable:
            parts.append("no agent can reach: " + ", ".join(unreachable))
        alive = [a for a in agents.values() if not a.failed]
        incapable = [
            f"{r.task.id} needs '{r.task.requires}'"
            for r in coordinator.tasks.values()
            if not r.closed
            and r.task.requires is not None
            and not any(r.task.requires in a.spec.capabilities for a in alive)
        ]
        if incapable:
            parts.append("no agent left that can do: " + ", ".join(incapable))
    if away:
        parts.append("agents not landed at home: " + ", ".join(away))
    return "; ".join(parts)
