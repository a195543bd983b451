"""Agents on their own machines, as the coordinator knows them: from their messages alone.

A :class:`RemoteAgent` stands in the mission session for an agent process elsewhere (``missionctl
agent``), so that the session's end check, its report, its safe stop and its journal read a
remote fleet as they read agents in process. Everything it says comes from the coordinator's
:class:`~missionctl.mission.views.AgentView` of the agent, that is from its heartbeats and
reports; its :class:`RemoteVehicle` is a read-only mirror that no one commands (the agent flies
its own vehicle).

Each :meth:`RemoteAgent.step` writes to the event log what the dry run's agent would have
written of itself: ``started``, ``arrived``, ``landed`` and ``returned_home`` as its heartbeats
show them, and ``agent_failed`` for an agent whose last heartbeat said it failed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from missionctl.allocation.oracle import PlannerCostOracle
from missionctl.allocation.state import AgentState, TaskState
from missionctl.mission.vehicle import VehicleBackend
from missionctl.mission.views import AgentView
from missionctl.outcome import Outcome
from missionctl.protocol import AgentCommand, TaskInfo, VehicleFlags
from missionctl.spec.model import Agent, Vec3

if TYPE_CHECKING:
    from missionctl.mission.coordinator import Coordinator
    from missionctl.planning import Planner

__all__ = ["RemoteAgent", "RemoteVehicle"]


class RemoteVehicle(VehicleBackend):
    """The coordinator's mirror of a vehicle flown by an agent on another machine.

    Its state is the agent's last heartbeat; its distance adds up across restarts of the agent
    process (each starts counting again from 0). Its commands do nothing and fail: the vehicle
    takes commands only from its own agent.
    """

    def __init__(self, name: str, view: AgentView, *, home_m: Vec3) -> None:
        self.name = name
        self._view = view
        self._home_m = home_m
        self._before_m = 0.0
        self._last_m = 0.0
        self._base_m = 0.0
        self._incarnation: int | None = None

    def _flag(self, flag: VehicleFlags) -> bool:
        return bool(self._view.flags & flag)

    def position_m(self) -> Vec3:
        return self._view.position_m

    def home_m(self) -> Vec3 | None:
        return self._home_m

    def is_armed(self) -> bool:
        return self._flag(VehicleFlags.ARMED)

    def in_offboard(self) -> bool:
        return self._flag(VehicleFlags.OFFBOARD)

    def is_flying(self) -> bool:
        return self._flag(VehicleFlags.FLYING)

    def is_landed(self) -> bool:
        return self._flag(VehicleFlags.LANDED)

    def at_home(self) -> bool:
        return self._flag(VehicleFlags.AT_HOME)

    @property
    def arrival_tolerance_m(self) -> float:
        return 0.0

    def restore_state(
        self,
        *,
        position_m: Vec3,
        home_m: Vec3 | None,
        flying: bool,
        armed: bool,
        offboard: bool,
    ) -> None:
        """A resumed coordinator: the vehicle as journaled, until its agent's next heartbeat."""
        flags = VehicleFlags.NONE
        for on, flag in (
            (flying, VehicleFlags.FLYING),
            (not flying, VehicleFlags.LANDED),
            (armed, VehicleFlags.ARMED),
            (offboard, VehicleFlags.OFFBOARD),
        ):
            if on:
                flags |= flag
        self._view.position_m, self._view.flags = position_m, flags

    def odometer_m(self) -> float | None:
        """The distance flown since this coordinator first heard each agent process, summed
        over its processes (a resumed coordinator does not count what was flown while it was
        down)."""
        view = self._view
        if view.distance_m is None:
            return self._before_m + self._last_m
        if view.incarnation != self._incarnation:
            self._incarnation = view.incarnation
            self._before_m += self._last_m
            self._base_m, self._last_m = view.distance_m, 0.0
        self._last_m = max(0.0, view.distance_m - self._base_m)
        return self._before_m + self._last_m

    def set_home(self) -> Outcome:
        return Outcome.FAILURE

    def arm(self) -> Outcome:
        return Outcome.FAILURE

    def set_offboard(self) -> Outcome:
        return Outcome.FAILURE

    def takeoff(self, height_m: float) -> Outcome:
        return Outcome.FAILURE

    def goto(self, target_m: Vec3) -> Outcome:
        return Outcome.FAILURE

    def hold(self) -> None:
        return None

    def land(self) -> Outcome:
        return Outcome.FAILURE


class RemoteAgent:
    """An agent on its own machine, as the coordinator's messages show it (see the module).

    Parameters
    ----------
    spec:
        The agent of the mission document.
    coordinator:
        The coordinator whose view of the agent this reads.
    planner:
        The coordinator's planner: what :meth:`bid_lengths_m` measures with (the agent bids with
        its own; this is only for the session's diagnosis of a mission that cannot end).
    """

    def __init__(self, spec: Agent, coordinator: Coordinator, planner: Planner) -> None:
        self.spec = spec
        self.name = spec.name
        self._coordinator = coordinator
        self._view = coordinator.views[spec.name]
        self.vehicle = RemoteVehicle(spec.name, self._view, home_m=spec.start_m)
        self.failed = False
        self.finished: list[tuple[str, float]] = []
        self._oracle = PlannerCostOracle(planner)
        self._executing: str | None = None
        self._state = "unknown"
        self._flying = False

    @property
    def view(self) -> AgentView:
        return self._view

    @property
    def joined(self) -> bool:
        return self._view.joined

    @property
    def in_contact(self) -> bool:
        return self._view.joined and not self._view.lost

    @property
    def command(self) -> AgentCommand | None:
        return self._view.command

    @property
    def task(self) -> TaskInfo | None:
        tid = self._view.executing
        rec = None if tid is None else self._coordinator.tasks.get(tid)
        return None if rec is None else TaskInfo.of(rec.task)

    def position_m(self) -> Vec3:
        return self._view.position_m

    def home_m(self) -> Vec3:
        return self.spec.start_m

    def state(self) -> str:
        if not self._view.joined:
            return "not joined"
        return self._view.state

    def at_rest_home(self) -> bool:
        view = self._view
        return (
            view.joined
            and view.executing is None
            and not view.queue
            and self.vehicle.is_landed()
            and self.vehicle.at_home()
        )

    def bid_lengths_m(self, goals_m: Sequence[Vec3]) -> np.ndarray:
        bidder = AgentState(name=self.name, position_m=self.position_m())
        goals = [TaskState(id=str(j), location_m=g) for j, g in enumerate(goals_m)]
        return self._oracle.agent_task_lengths([bidder], goals)[0]

    def fail(self, now_s: float, reason: str) -> None:
        """Only the agent's own process can fail it; the coordinator learns of it by message."""
        raise NotImplementedError("an agent on another machine cannot be failed from here")

    def restore_clock(self, now_s: float, *, flying: bool) -> None:
        self._flying = flying

    def step(self, now_s: float) -> None:
        """Bring the finished list up to date and log what the heartbeats show changed."""
        view, log = self._view, self._coordinator.log
        done = {tid for tid, _ in self.finished}
        new = sorted(
            (r.finished_s, r.task.id)
            for r in self._coordinator.tasks.values()
            if r.status == "finished"
            and r.agent == self.name
            and r.finished_s is not None
            and r.task.id not in done
        )
        self.finished.extend((tid, t) for t, tid in new)
        if self.failed:
            return
        if view.state == "failed":
            self.failed = True
            log.append(now_s, "agent_failed", agent=self.name, task=view.executing, reason="remote")
            return
        if view.executing != self._executing:
            self._executing = view.executing
            if view.executing is not None:
                log.append(now_s, "started", agent=self.name, task=view.executing)
        if view.state != self._state:
            if view.state == "inspecting" and view.executing is not None:
                log.append(now_s, "arrived", agent=self.name, task=view.executing)
            self._state = view.state
        flying = self.vehicle.is_flying()
        if self._flying and not flying:
            at_home = self.vehicle.at_home()
            if at_home:
                log.append(now_s, "returned_home", agent=self.name)
            log.append(now_s, "landed", agent=self.name, at_home=at_home)
        self._flying = flying
