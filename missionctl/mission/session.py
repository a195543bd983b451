"""``MissionRun``: one mission as an object, with its parts and one loop for every way to run it.

Its parts are the :class:`~missionctl.mission.coordinator.Coordinator`, the transport (the
:class:`~missionctl.transport.SimulatedMesh`), the agents (each with its vehicle and planner)
and a :class:`~missionctl.mission.clock.MissionClock`. Each :meth:`MissionRun.step` at mission
time t does, in order:

1. scripted events due by t: operator adds and cancels, agent failures;
2. the radio state of every agent (mesh range, loss windows), logged when it changes;
3. every agent ticks its root tree and sends its reports and heartbeat;
4. the coordinator reads what reached it, detects lost agents, reallocates, holds a round if due;
5. the end check.

:meth:`MissionRun.advance` then moves simulated vehicles by ``dt_s`` and sleeps on the clock
until the next step. The same loop serves a dry run (virtual clock), ``--realtime`` (paced),
PX4 (wall clock) and a rehearsal (the emulator's scaled clock): only the clock and the vehicles
differ. The mission ends when every task is closed (finished, cancelled or assumed done), no
scripted event is pending, and every agent that has not failed is landed at home with nothing
to do; after an abort, once every agent is home.

A fleet of agents on their own machines (``transport=``, a network transport): the session then
holds no agent and no vehicle, only a :class:`~missionctl.mission.remote.RemoteAgent` per agent,
drawn from its messages. The mission clock starts once every agent has joined (or when the
operator starts a paused mission); until then the coordinator only welcomes agents and hears
their heartbeats.

The operator methods (:meth:`add_task`, :meth:`edit_task`, :meth:`cancel_task`,
:meth:`command_agent`, :meth:`pause`, :meth:`resume`, :meth:`abort`) and :meth:`snapshot` may be
called from another thread between steps: one lock serializes them with :meth:`step`.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

from missionctl.errors import Conflict, MissionError
from missionctl.maps.loading import load_mission_map
from missionctl.maps.pointcheck import task_point_ceiling_m
from missionctl.mission import operator
from missionctl.mission.agent import MissionAgent
from missionctl.mission.behaviour import root_node_names
from missionctl.mission.clock import Clock, MissionClock, WallClock
from missionctl.mission.coordinator import Coordinator
from missionctl.mission.events import AddTask, CancelTask, EventLog, OperatorEvent
from missionctl.mission.member import FleetMember
from missionctl.mission.preflight import (
    check_behaviour,
    check_ceilings,
    check_faults,
    check_points,
    check_reachable,
    mission_tasks,
    scripted_events,
)
from missionctl.mission.progress import MissionProgress, progress_of, timeout_message
from missionctl.mission.remote import RemoteAgent
from missionctl.mission.reporting import Tracker, build_report, interruption
from missionctl.mission.result import MissionReport
from missionctl.mission.vehicle import VehicleBackend
from missionctl.mission.views import AgentSnapshot, MissionSnapshot, MissionState, TaskSnapshot
from missionctl.protocol import COORDINATOR, AgentCommand
from missionctl.spec.model import Fault, Mission, Task, Vec3
from missionctl.transport.base import Transport
from missionctl.transport.mesh import SimulatedMesh

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.maps.cache import MapCache
    from missionctl.maps.progress import Report
    from missionctl.planning import Planner

__all__ = ["MissionRun", "load_mission_map"]


class MissionRun:
    """One mission, stepped from outside: :meth:`step`, then :meth:`advance`, until :attr:`done`.

    Parameters
    ----------
    mission:
        The loaded mission.
    policy:
        Override of ``auction.policy`` (a name in the allocation policy registry).
    faults:
        Extra scripted faults (``--fail``, ``--comm-loss``), added to ``mission.faults``.
    operator_events:
        Extra :class:`AddTask` / :class:`CancelTask` events, added to those of the mission.
    vehicles:
        Vehicle backends by agent name, already connected and ready: ``Px4Vehicle`` objects, or
        the simulator's. Or a function of the map that makes them, called once the mission has
        passed its checks (:func:`missionctl.dry_run.dry_run` gives one). None with
        ``transport``.
    transport:
        A network transport to agents on their own machines (the coordinator's side); then the
        session has no vehicles and no scripted faults.
    bid_timeout_s:
        With ``transport``: how long a round waits for bids [s of mission time].
    time_scale:
        With ``transport``: the mission seconds per wall second of ``clock``, which agents on
        other machines follow.
    clock:
        The clock underneath mission time; default a :class:`WallClock` (a dry run's is a
        :class:`VirtualClock`). Mission time 0 is the first step.
    voxel_map, planner:
        Reuse an already loaded map / planner (benchmarks); by default loaded from the mission,
        with a planner per flight ceiling (each agent flies under its own, see
        :mod:`missionctl.maps.ceiling`). A given planner serves every agent.
    cache:
        The map cache (:mod:`missionctl.maps.cache`) to find the map and its planner graphs in
        and to keep them in; none by default.
    report:
        Progress of the set-up (map import, planner graphs), as ``report(stage, fraction)``.
    dt_s:
        Step of the loop [s of mission time].
    max_duration_s:
        Guard: :meth:`step` raises :class:`MissionError` if the mission has not ended by then.
    paused:
        Start paused: mission time stands at 0 and nothing moves until :meth:`resume`.
    log_bids:
        Log every agent's bids in every round (``bid`` events), not only the round's summary
        (``bids``): at 50 agents x 500 tasks that is millions of entries.
    """

    def __init__(
        self,
        mission: Mission,
        *,
        policy: str | None = None,
        faults: Sequence[Fault] = (),
        operator_events: Sequence[OperatorEvent] = (),
        vehicles: Mapping[str, VehicleBackend]
        | Callable[[VoxelMap], Mapping[str, VehicleBackend]]
        | None = None,
        transport: Transport | None = None,
        bid_timeout_s: float = 1.0,
        time_scale: float = 1.0,
        clock: Clock | None = None,
        voxel_map: VoxelMap | None = None,
        planner: Planner | None = None,
        dt_s: float = 0.2,
        max_duration_s: float = 3600.0,
        paused: bool = False,
        cache: MapCache | None = None,
        report: Report | None = None,
        log_bids: bool = False,
    ) -> None:
        from missionctl.allocation.oracle import PlannerCostOracle
        from missionctl.allocation.policy import make_policy
        from missionctl.planning import fleet_planners

        self.mission = mission
        self.dt_s = dt_s
        #: Mission seconds per wall second, as told to agents on other machines.
        self.time_scale = time_scale
        self.max_duration_s = max_duration_s
        all_faults = (*mission.faults, *faults)
        check_faults(mission, all_faults)
        #: Whether the agents run on their own machines (``transport`` given).
        self.remote = transport is not None
        if self.remote and all_faults:
            raise MissionError(
                "scripted faults (faults:, --fail, --comm-loss) need agents in this process; "
                "agents on their own machines fail and lose contact for real"
            )
        if (vehicles is None) == (transport is None):
            raise ValueError("give MissionRun either vehicles or a transport")
        self.pending: list[OperatorEvent] = scripted_events(mission, operator_events)
        self._finished_at_s: float | None = None
        self.settings = (
            mission.auction
            if policy is None
            else dataclasses.replace(mission.auction, policy=policy)
        )
        tasks = mission_tasks(mission, self.pending)
        check_behaviour(mission, tasks)  # before the map: it costs nothing next to loading one
        self.grid = (
            voxel_map
            if voxel_map is not None
            else load_mission_map(mission, cache=cache, report=report)
        )
        if planner is None:
            planners = fleet_planners(mission, self.grid, cache=cache, report=report)
            self.planner: Planner = planners.map_planner
            self.planners: dict[str, Planner] = planners.by_agent
        else:
            self.planner = planner
            self.planners = {a.name: planner for a in mission.agents}
        for shared in {id(p): p for p in self.planners.values()}.values():
            shared.clear_searches()
        check_points(mission, self.pending, self.grid)
        check_ceilings(mission, self.grid, self.planners)
        check_reachable(mission, tasks, self.planners)
        self.fleet: dict[str, VehicleBackend] = {}
        if vehicles is not None:
            self.fleet = _fleet(mission, vehicles(self.grid) if callable(vehicles) else vehicles)
        self.log = EventLog()
        windows: dict[str, list[tuple[float, float]]] = {}
        for f in all_faults:
            if f.comm_loss_s is not None:
                windows.setdefault(f.agent, []).append(f.comm_loss_s)
        self._fail_at = sorted(
            (f.fail_at_s, f.agent) for f in all_faults if f.fail_at_s is not None
        )
        self.mesh: SimulatedMesh | None = None
        if transport is None:
            self.mesh = SimulatedMesh(
                [a.name for a in mission.agents],
                position_of=lambda name: self.fleet[name].position_m(),
                nodes=mission.comms_nodes,
                loss_windows_s=windows,
            )
        self.transport: Transport = transport if transport is not None else self.mesh  # type: ignore[assignment]
        grid = self.grid

        def is_free(p: Vec3) -> bool:
            from missionctl.maps.occupancy import points_blocked

            return not bool(points_blocked(grid, p)[0])

        self.coordinator = Coordinator(
            self.settings,
            mission.agents,
            policy=make_policy(self.settings),
            task_oracle=PlannerCostOracle(self.planner),
            endpoint=self.transport.endpoint(COORDINATOR),
            synchronous=self.transport.synchronous,
            log=self.log,
            log_bids=log_bids,
            bid_timeout_s=bid_timeout_s,
        )
        self.agents: dict[str, FleetMember] = {}
        for a in mission.agents:
            if self.remote:
                self.agents[a.name] = RemoteAgent(a, self.coordinator, self.planner)
                continue
            self.agents[a.name] = MissionAgent(
                a,
                self.fleet[a.name],
                self.planners[a.name],
                self.transport.endpoint(a.name),
                idle_timeout_s=mission.default_behaviour.idle_timeout_s,
                is_free=is_free,
                log=self.log.append,
            )
        for t in mission.tasks:
            if t.added_at_s <= 0:
                self.coordinator.add_task(t, 0.0)
        self.tracker = Tracker(self.agents)
        self.clock = MissionClock(clock if clock is not None else WallClock())
        self.done = False
        self._state = MissionState.PAUSED if paused else MissionState.RUNNING
        #: Set by :meth:`stop`: how the agents come down (``return_home``, ``land``,
        #: ``hold_then_land``) and why (``abort``, ``SIGINT``, ``error: ...``).
        self.stop_action: str | None = None
        self.stop_reason: str | None = None
        self._land_at_s: float | None = None
        #: Bytes a resumed mission's first life exchanged (its transport starts at 0).
        self.bytes_before = 0
        self._next_s = 0.0
        self._lock = threading.RLock()
        self._names: dict[tuple[str, str], tuple[str, ...]] = {}
        #: Asked last, when the mission could finish: False keeps it running (a served mission
        #: with an operator's task acknowledged but not yet in the pool).
        self.may_finish: Callable[[], bool] = lambda: True
        #: A remote fleet starts its clock once every agent has joined (unless the operator
        #: starts it first).
        self._wait_for_agents = self.remote
        links = self.coordinator.links
        if links is not None:
            links.time_scale = time_scale

    # -- the loop -----------------------------------------------------------------------------
    def start_at(self, t_s: float) -> None:
        """Start the clock at mission time ``t_s`` (a mission resumed from its journal), with
        the scripted failures due by then left out: they already happened."""
        self.clock.start(t_s)
        self._next_s = t_s
        self._fail_at = [(t, who) for t, who in self._fail_at if t > t_s + 1e-9]

    @property
    def state(self) -> MissionState:
        return self._state

    def now_s(self) -> float:
        return self.clock.now_s()

    def step(self) -> None:
        """One step at the clock's time: events due, radio, agents, coordinator, end check.

        Raises :class:`MissionError` when the mission cannot end (the duration guard, or every
        agent failed with tasks left). Before the first :meth:`resume` of a paused run, nothing.
        """
        with self._lock:
            if not self.clock.started:
                if self.remote:
                    self.coordinator.listen(0.0)  # welcome the agents as they join
                if self._state is MissionState.PAUSED or (
                    self._wait_for_agents and not self.all_joined()
                ):
                    return
                self.clock.start()  # mission time 0: the fleet is ready and the loop runs
                if self.coordinator.links is not None:
                    self.coordinator.links.started = True
            self._step(self.clock.now_s())
            if self.coordinator.links is not None:
                self.coordinator.links.state = self._state.value

    def keep_alive(self) -> None:
        """What a fleet on other machines needs while the session does not step (before the
        start, and after the end): agents are welcomed, heard and, once started, beaconed, so
        that they learn that the mission is over."""
        with self._lock:
            if self.coordinator.links is None:
                return
            if not self.clock.started:
                self.coordinator.listen(0.0)
                return
            self.coordinator.links.state = self._state.value
            self.coordinator.listen(self.clock.now_s(), started=True)

    def all_joined(self) -> bool:
        """Whether every agent has joined the coordinator (always, for agents in process)."""
        return all(v.joined for v in self.coordinator.views.values())

    def _step(self, now: float) -> None:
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
            self.transport.silence(who)
        for name, up in self.transport.update(now):
            if not agents[name].failed:
                self.log.append(now, "comm_restored" if up else "comm_lost", agent=name)
        if not self.remote:
            for agent in agents.values():
                agent.step(now)
        coordinator.step(now)
        if self.remote:
            for agent in agents.values():
                agent.step(now)  # what the coordinator just heard of them
        self.tracker.record(now)
        self._check_end(now)

    def _check_end(self, now: float) -> None:
        agents, pending = self.agents, self.pending
        if self._state is MissionState.ABORTED:
            if self._land_at_s is not None and now + 1e-9 >= self._land_at_s:
                self._land_at_s = None
                self._command_all(AgentCommand.LAND)
            self.done = self._land_at_s is None and self._stopped_at_rest()
            return
        at_rest = all(a.failed or a.at_rest_home() for a in agents.values())
        if not pending and self.coordinator.all_closed and at_rest and self.may_finish():
            self.done = True
            self._state = MissionState.FINISHED
            self._finished_at_s = now
            return
        if now >= self.max_duration_s:
            raise MissionError(timeout_message(now, self.coordinator, agents))
        if all(a.failed for a in agents.values()):
            # Nobody is left to fly: once the coordinator has had its heartbeat timeout to
            # conclude (assume_done closes the tasks in execution), an open task that no pending
            # cancel will close stays open forever.
            last_s = max(e.t_s for e in self.log.of_type("agent_failed"))
            cancels = {e.task_id for e in pending if isinstance(e, CancelTask)}
            stuck = [
                f"{r.task.id} ({r.status})"
                for r in self.coordinator.tasks.values()
                if not r.closed and r.task.id not in cancels
            ]
            if stuck and now >= last_s + self.settings.heartbeat_timeout_s + self.dt_s:
                raise MissionError(
                    f"every agent has failed (the last at {last_s:g} s); tasks that cannot be "
                    "done: " + ", ".join(stuck)
                )

    def advance(self) -> None:
        """Move on to the next step: simulated vehicles integrate ``dt_s`` of mission time, and
        the clock sleeps until the step is due (a virtual clock jumps to it)."""
        if not self.clock.started:
            if self.remote:  # waiting for the agents to join: at the pace of a step
                base = self.clock.base
                base.sleep_until(base.now_s() + self.dt_s)
            return
        for vehicle in self.fleet.values():
            vehicle.advance(self.dt_s)
        # Steps are due on a fixed schedule; a loop that fell more than a step behind (a
        # stalled machine) resumes from now rather than rushing through the missed ones.
        self._next_s = max(self._next_s + self.dt_s, self.clock.now_s() - self.dt_s)
        self.clock.sleep_until(self._next_s)

    def run(self) -> MissionReport:
        """Step and advance until :attr:`done`; the report."""
        while True:
            self.step()
            if self.done:
                return self.report()
            self.advance()

    def progress(self) -> MissionProgress:
        return progress_of(self.clock.now_s(), self.coordinator, self.agents, self.tracker)

    def report(self) -> MissionReport:
        """The report, so far or at the end (the contract of ``run --report``)."""
        with self._lock:
            # A fleet on other machines is told that the mission is over for a while after it
            # is (the clock runs on meanwhile): its duration ends when it finished.
            end = self._finished_at_s if self.remote else None
            report = build_report(
                duration_s=self.clock.now_s() if end is None else end,
                mission=self.mission,
                coordinator=self.coordinator,
                agents=self.agents,
                tracker=self.tracker,
                log=self.log,
                bytes_exchanged=self.bytes_before + self.transport.bytes_sent,
            )
            marker = interruption(
                list(self.log), action=self.stop_action, reason=self.stop_reason, settled=self.done
            )
            return report if marker is None else dataclasses.replace(report, interrupted=marker)

    # -- the operator -------------------------------------------------------------------------
    def add_task(self, task: Task) -> None:
        """Add a task now (``Conflict`` for a taken id, ``BadLocation`` off free space).

        A finished mission (every task closed, the fleet home) runs again for it: a served
        mission keeps serving so that the operator can add points after the last one."""
        with self._lock:
            if any(isinstance(e, AddTask) and e.task.id == task.id for e in self.pending):
                # The mission adds it later itself: the operator's would be overwritten then.
                raise Conflict(f"task id '{task.id}' is already taken")
            operator.add_task(
                self.coordinator,
                self.grid,
                task,
                self.clock.now_s(),
                ceiling_m=task_point_ceiling_m(self.mission, self.grid, task),
            )
            if self._state is MissionState.FINISHED:
                self._state = MissionState.RUNNING
                self.done = False

    def edit_task(
        self,
        task_id: str,
        *,
        location_m: Vec3 | None = None,
        priority: float | None = None,
        dwell_s: float | None = None,
    ) -> Task:
        """Move a task, or change its priority or dwell, before it starts (else ``Conflict``)."""
        with self._lock:
            rec = self.coordinator.tasks.get(task_id)
            return operator.edit_task(
                self.coordinator,
                self.grid,
                task_id,
                self.clock.now_s(),
                location_m=location_m,
                priority=priority,
                dwell_s=dwell_s,
                ceiling_m=None
                if rec is None
                else task_point_ceiling_m(self.mission, self.grid, rec.task),
            )

    def cancel_task(self, task_id: str) -> None:
        """Cancel a task (``UnknownEntity`` for an unknown id, ``Conflict`` if closed)."""
        with self._lock:
            operator.cancel_task(self.coordinator, task_id, self.clock.now_s())

    def command_agent(self, name: str, command: AgentCommand | str) -> None:
        """Send an operator command to one agent (``return_home``, ``hold``, ``land``, ...)."""
        with self._lock:
            operator.command_agent(
                self.coordinator, name, AgentCommand(command), self.clock.now_s()
            )

    def pause(self) -> None:
        """Stop the auction and hold every agent in place (mission time runs on)."""
        with self._lock:
            if self._state is not MissionState.RUNNING:
                return
            self._state = MissionState.PAUSED
            self.coordinator.paused = True
            self.log.append(self.clock.now_s(), "mission_paused")
            for name in self.agents:
                self.coordinator.send_command(name, AgentCommand.HOLD)

    def resume(self) -> None:
        """Start a paused mission, or resume one paused by :meth:`pause`."""
        with self._lock:
            if self._state is not MissionState.PAUSED:
                return
            self._state = MissionState.RUNNING
            if not self.coordinator.paused:
                # Never started: the first step starts the clock, with the agents that have
                # joined by then (the operator said so).
                self._wait_for_agents = False
                return
            self.coordinator.paused = False
            self.log.append(self.clock.now_s(), "mission_resumed")
            for name, view in self.coordinator.views.items():
                # An agent the operator commanded on its own keeps that command.
                self.coordinator.send_command(name, view.command or AgentCommand.RESUME)
            self.coordinator.request_round()

    def abort(self) -> None:
        """End the auction for good and send every agent home to land."""
        self.stop("return_home", reason="abort")

    def stop(self, action: str, *, reason: str, hold_s: float = 0.0) -> None:
        """End the auction for good and bring every agent down (the safe stop).

        ``action`` is ``return_home`` (fly home and land), ``land`` (where it is) or
        ``hold_then_land`` (hover ``hold_s`` of mission time, then land). The run is done once
        every agent that has not failed is on the ground and disarmed (and home, for
        ``return_home``). A later call may change the action: a second signal turns a return
        home into a landing where they are.
        """
        with self._lock:
            if self.done or action == self.stop_action:
                return
            if action not in ("return_home", "land", "hold_then_land"):
                raise ValueError(f"unknown stop action {action!r}")
            if not self.clock.started:
                self.clock.start()
            now = self.clock.now_s()
            self._state = MissionState.ABORTED
            self.coordinator.aborted = True
            self.pending.clear()
            self.stop_action, self.stop_reason = action, reason
            self.log.append(now, "mission_aborted", action=action, reason=reason)
            self._land_at_s = now + hold_s if action == "hold_then_land" else None
            self._command_all(
                {
                    "return_home": AgentCommand.RETURN_HOME,
                    "land": AgentCommand.LAND,
                    "hold_then_land": AgentCommand.HOLD,
                }[action]
            )

    def _command_all(self, command: AgentCommand) -> None:
        for name, agent in self.agents.items():
            if not agent.failed:
                operator.command_agent(self.coordinator, name, command, self.clock.now_s())

    def _stopped_at_rest(self) -> bool:
        for agent in self.agents.values():
            if agent.failed:
                continue
            vehicle = agent.vehicle
            if not vehicle.is_landed() or vehicle.is_armed():
                return False
            if self.stop_action == "return_home" and not agent.at_rest_home():
                return False
        return True

    def snapshot(self) -> MissionSnapshot:
        """The mission now, as the coordinator knows it (through the agents' messages)."""
        with self._lock:
            c = self.coordinator
            agents = []
            for name, view in c.views.items():
                names = self._tree_names(name, view.tree_type) if view.tree else ()
                agents.append(
                    AgentSnapshot(
                        name=name,
                        position_m=view.position_m,
                        state=view.state,
                        executing=view.executing,
                        queue=view.queue,
                        battery=view.battery,
                        last_heard_s=view.last_heard_s,
                        lost=view.lost,
                        link=self._link(name),
                        command=view.command,
                        tree=tuple(zip(names, view.tree, strict=True)),
                        joined=view.joined,
                    )
                )
            return MissionSnapshot(
                t_s=self.clock.now_s(),
                state=self._state,
                rounds=c.rounds,
                tasks=tuple(TaskSnapshot.of(r) for r in c.tasks.values()),
                agents=tuple(agents),
            )

    def _link(self, name: str) -> bool:
        if self.mesh is not None:
            return self.mesh.link_up(name)
        return self.agents[name].in_contact

    def _tree_names(self, agent: str, task_type: str) -> tuple[str, ...]:
        key = (agent, task_type)
        if key not in self._names:
            library = self.coordinator.specs[agent].library
            self._names[key] = root_node_names(library, task_type)
        return self._names[key]


def _fleet(mission: Mission, vehicles: Mapping[str, VehicleBackend]) -> dict[str, VehicleBackend]:
    missing = [a.name for a in mission.agents if a.name not in vehicles]
    if missing:
        raise MissionError(f"no vehicle backend given for agent '{missing[0]}'")
    return {a.name: vehicles[a.name] for a in mission.agents}
