"""The agent: local bidding from its own planner, and local autonomy by behaviour tree.

An agent holds the task it executes and its queue of awarded tasks. Every step it ticks the root
tree, which runs the task tree while a task is held (``has_task``) and the default tree (return
home and land) once no task has been held for the idle timeout (``idle_timeout_elapsed``). Once
the task tree reports "At goal point" the agent hovers for the task's ``dwell_s`` and reports the
task finished.

Out of contact with the coordinator the agent finishes its current task, drops the rest of its
queue (the coordinator re-announces it) and at once runs the default behaviour, which brings it
home: back toward the base station and communication range (the reference behaviour).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from missionctl.bt.primitives import Outcome, PrimitiveRegistry
from missionctl.errors import NoPath
from missionctl.mission.behaviour import TreeRunnerLike, check_bindings, make_root_runner
from missionctl.mission.primitives import AgentPrimitives
from missionctl.spec.model import Agent, Task, Vec3
from missionctl.vehicles.base import VehicleBackend

__all__ = ["MissionAgent"]

#: ``log(t_s, type, agent=..., task=..., **data)``: where the agent writes what it did.
LogFn = Callable[..., Any]


class MissionAgent:
    """One agent of the fleet.

    Parameters
    ----------
    spec:
        The agent of the mission document (library, speeds, capabilities).
    vehicle:
        Its vehicle backend (``SimVehicle`` in a dry run, ``Px4Vehicle`` on a real mission).
    planner:
        Its planner (``missionctl.planning.Planner``) over its own map: bids and paths.
    idle_timeout_s:
        Time without a task after which the default tree runs.
    is_free:
        Whether a point is in free space (for the return-home hover point).
    log:
        Event sink, ``log(t_s, type, agent=..., task=..., **data)``.
    tolerance_m:
        How close counts as "at" a point [m]; default the vehicle's ``arrival_tolerance_m``
        (0.25 m when it has none).
    """

    def __init__(
        self,
        spec: Agent,
        vehicle: VehicleBackend,
        planner: Any,
        *,
        idle_timeout_s: float,
        is_free: Callable[[Vec3], bool],
        log: LogFn,
        tolerance_m: float | None = None,
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.vehicle = vehicle
        self.planner = planner
        self.idle_timeout_s = idle_timeout_s
        self.task: Task | None = None
        self.queue: list[Task] = []
        self.in_contact = True
        self.failed = False
        self.finished: list[tuple[str, float]] = []
        self.outbox: list[dict[str, Any]] = []
        self._log = log
        self._now_s = 0.0
        self._idle_since_s = 0.0
        self._dwell_start_s: float | None = None
        self._was_flying = False
        self._default_active = False
        self._task_type = "inspect"
        self._dirty = True
        self._last_signature: tuple[Any, ...] | None = None
        self._last_outcome = Outcome.FAILURE
        self.primitives = AgentPrimitives(
            vehicle,
            planner,
            goal_m=lambda: None if self.task is None else self.task.location_m,
            home_fallback_m=spec.start_m,
            takeoff_height_m=spec.takeoff_height_m,
            # "At" a point means where the vehicle's own goto counts as arrived: exactly there
            # for the simulator, within its position tolerance for PX4.
            tolerance_m=tolerance_m
            if tolerance_m is not None
            else float(getattr(vehicle, "arrival_tolerance_m", 0.25)),
            is_free=is_free,
        )
        self.registry = PrimitiveRegistry()
        self.primitives.register(self.registry)
        self.registry.register_condition("has_task", lambda: self.task is not None)
        self.registry.register_condition("idle_timeout_elapsed", self.idle_timeout_elapsed)
        check_bindings(spec.library, self.registry, agent=self.name)
        self._runners: dict[str, TreeRunnerLike] = {}

    # -- what the coordinator sees ------------------------------------------------------------
    def position_m(self) -> Vec3:
        return self.vehicle.position_m()

    def bid_lengths_m(self, goals_m: Sequence[Vec3]) -> np.ndarray:
        """Path lengths [m] from where the agent is to each goal; ``inf`` where unreachable.

        Each length is one lookup in the planner's cached cost-to-go field of that goal. A goal
        the planner refuses (``NoPath``) cannot be bid on; any other error is a bug and raises.
        """
        start = np.asarray([self.position_m()], dtype=float)
        out = np.full(len(goals_m), math.inf)
        for j, goal in enumerate(goals_m):
            try:
                out[j] = float(np.asarray(self.planner.lengths_m(start, tuple(goal)))[0])
            except NoPath:
                out[j] = math.inf
        return out

    def heartbeat(self) -> dict[str, Any]:
        return {
            "agent": self.name,
            "t_s": self._now_s,
            "position_m": self.position_m(),
            "executing": None if self.task is None else self.task.id,
            "queue": [t.id for t in self.queue],
        }

    def idle_timeout_elapsed(self) -> bool:
        if self.task is not None:
            return False
        # Out of contact the agent heads home at once: home is where the radio link is.
        return not self.in_contact or self._now_s - self._idle_since_s >= self.idle_timeout_s

    def state(self) -> str:
        """A short human-readable state for live progress."""
        v = self.vehicle
        if self.failed:
            return "failed"
        if self.task is not None:
            if self._dwell_start_s is not None:
                return "inspecting"
            return "to task" if v.is_flying() else "taking off"
        if v.is_flying():
            return "returning" if self._default_active else "hovering"
        return "landed"

    # -- messages from the coordinator --------------------------------------------------------
    def receive_award(self, queue: Sequence[Task]) -> None:
        """The agent's new ordered queue; the task in execution, if kept, is at its head."""
        ids = [t.id for t in queue]
        self._dirty = True
        if self.task is not None and self.task.id not in ids:
            self._log(self._now_s, "preempted", agent=self.name, task=self.task.id)
            self._drop_current()
        self.queue = [t for t in queue if self.task is None or t.id != self.task.id]

    def receive_cancel(self, task_id: str) -> None:
        """The operator cancelled the task, or another agent finished it first."""
        self._dirty = True
        self.queue = [t for t in self.queue if t.id != task_id]
        if self.task is not None and self.task.id == task_id:
            self._drop_current()

    def _drop_current(self) -> None:
        self.task = None
        self._dwell_start_s = None
        self._idle_since_s = self._now_s
        self.primitives.halt_motion()

    # -- local autonomy -----------------------------------------------------------------------
    def fail(self, now_s: float, reason: str) -> None:
        """The agent stops dead and never speaks again (logged as ``agent_failed``).

        A scripted failure stops a simulated vehicle too (its ``fail()``); a real vehicle that
        reported a fault is left to its autopilot and pilot.
        """
        if self.failed:
            return
        self.failed = True
        stop = getattr(self.vehicle, "fail", None)
        if stop is not None and reason == "scripted":
            stop()
        self._log(
            now_s,
            "agent_failed",
            agent=self.name,
            task=None if self.task is None else self.task.id,
            reason=reason,
            position_m=list(self.position_m()),
        )

    def _runner(self) -> TreeRunnerLike:
        task_type = self.task.type if self.task is not None else self._task_type
        self._task_type = task_type
        runner = self._runners.get(task_type)
        if runner is None:
            runner = make_root_runner(self.spec.library, task_type, self.registry)
            self._runners[task_type] = runner
        return runner

    def _signature(self) -> tuple[Any, ...] | None:
        """Everything the tree's conditions read, or None when ticks cannot be skipped.

        Only a vehicle that reports ``busy()`` (the simulator) qualifies. A memoryless tree over
        unchanged conditions takes the same branch and re-issues the same idempotent command, so
        a tick with the same signature as the last one can be skipped (exact in a dry run). While
        a command is in progress (busy) no condition changes until it completes, so the position
        is left out then.
        """
        busy = getattr(self.vehicle, "busy", None)
        if busy is None:
            return None
        v = self.vehicle
        moving = bool(busy())
        return (
            moving,
            None if moving else v.position_m(),
            v.is_flying(),
            v.is_landed(),
            v.is_armed(),
            v.in_offboard(),
            v.home_m(),
            None if self.task is None else self.task.id,
            self.idle_timeout_elapsed(),
            self.in_contact,
        )

    def step(self, now_s: float) -> None:
        """One tick of the agent at mission time ``now_s``."""
        if self.failed:
            return
        self._now_s = now_s
        # A vehicle that left our control unasked (failsafe, mode change, RC override) ends the
        # agent: it stops speaking, so the coordinator's lost-agent policy takes over its task.
        fault = self.vehicle.fault()
        if fault is not None:
            self.fail(now_s, fault)
            return
        if self.task is None and self.queue:
            self.task = self.queue.pop(0)
            self._dwell_start_s = None
            self._default_active = False
            self._log(now_s, "started", agent=self.name, task=self.task.id)
            self.outbox.append({"type": "started", "task": self.task.id, "t_s": now_s})
        sig = self._signature()
        if self._dirty or sig is None or sig != self._last_signature:
            self._dirty = False
            self._default_active = self.task is None and self.idle_timeout_elapsed()
            if self.task is None and not self._default_active and self.vehicle.is_flying():
                self.vehicle.hold()  # waiting for an award: hover in place
            self._last_outcome = self._runner().tick()
            after = self._signature()
            # Only a tick that changed nothing is known to repeat itself (a halt that ran after
            # a new command, for one, leaves work for the next tick).
            self._last_signature = after if after == sig else None
        if self.task is not None and self._last_outcome is Outcome.SUCCESS:
            self._dwell(now_s)
        self._note_transitions(now_s)

    def _dwell(self, now_s: float) -> None:
        assert self.task is not None
        if self._dwell_start_s is None:
            self._dwell_start_s = now_s
            self.vehicle.hold()
            self._log(now_s, "arrived", agent=self.name, task=self.task.id)
        if now_s - self._dwell_start_s + 1e-9 >= self.task.dwell_s:
            tid = self.task.id
            self.finished.append((tid, now_s))
            self.outbox.append({"type": "finished", "task": tid, "t_s": now_s})
            self.task = None
            self._dwell_start_s = None
            self._idle_since_s = now_s
            if not self.in_contact:
                # Out of contact: finish only the current task; the rest goes back to the pool.
                self.queue = []

    def _note_transitions(self, now_s: float) -> None:
        flying = self.vehicle.is_flying()
        if self._was_flying and not flying:
            at_home = self.primitives.at_home()
            if at_home:
                self._log(now_s, "returned_home", agent=self.name)
            self._log(now_s, "landed", agent=self.name, at_home=at_home)
        self._was_flying = flying

    def at_rest_home(self) -> bool:
        """Landed at home with nothing to do: what the end of a mission waits for."""
        return (
            self.task is None
            and not self.queue
            and self.vehicle.is_landed()
            and self.primitives.at_home()
        )
