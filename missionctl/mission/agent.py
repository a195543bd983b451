"""The agent: local bidding from its own planner, and local autonomy by behaviour tree.

An agent sees the coordinator only through the messages of :mod:`missionctl.protocol` that
reach its transport endpoint, plus its own vehicle and planner. It answers every announce with
a :class:`~missionctl.protocol.Bid`, takes the queue of each :class:`~missionctl.protocol.Award`,
and every step ticks the root tree, which runs the task tree while a task is held (``has_task``)
and the default tree (return home and land) once no task has been held for the idle timeout
(``idle_timeout_elapsed``). Once the task tree reports "At goal point" the agent hovers for the
task's ``dwell_s`` and reports the task finished. It sends a heartbeat with its whole state every
step while in contact (or, with ``heartbeat_period_s``, at least that often and whenever what it
holds or does changes: what a radio link wants).

Out of contact with the coordinator the agent finishes its current task, drops the rest of its
queue (the coordinator re-announces it) and at once runs the default behaviour, which brings it
home: back toward the base station and communication range (the reference behaviour). Its
``started`` and ``finished`` reports wait until contact returns.

Awards, cancels and commands carry a per-agent sequence number; one not newer than the last
applied is ignored, so a repeated or late message changes nothing.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from missionctl.allocation.oracle import PlannerCostOracle
from missionctl.allocation.state import AgentState
from missionctl.bt.primitives import PrimitiveRegistry
from missionctl.mission.behaviour import TreeRunnerLike, check_bindings, make_root_runner
from missionctl.mission.bidding import AgentPool
from missionctl.mission.primitives import AgentPrimitives
from missionctl.mission.vehicle import VehicleBackend
from missionctl.outcome import Outcome
from missionctl.protocol import (
    COORDINATOR,
    AgentCommand,
    Announce,
    Award,
    Bid,
    Cancel,
    Command,
    Finished,
    Heartbeat,
    Message,
    Started,
    TaskInfo,
    VehicleFlags,
)
from missionctl.spec.model import Agent, Vec3
from missionctl.transport.base import Endpoint

if TYPE_CHECKING:
    from missionctl.planning import Planner

__all__ = ["LogFn", "MissionAgent"]

#: ``log(t_s, type, agent=..., task=..., **data)``: where the agent records what it did.
LogFn = Callable[..., object]

#: Commands that take the agent out of the auction and drop its task and queue.
_DROPPING = (AgentCommand.RETURN_HOME, AgentCommand.LAND)

#: Every combination of :class:`VehicleFlags`, by its bits.
_FLAGS = tuple(VehicleFlags(bits) for bits in range(32))
_FLYING, _LANDED, _ARMED = (
    int(VehicleFlags.FLYING),
    int(VehicleFlags.LANDED),
    int(VehicleFlags.ARMED),
)
_OFFBOARD, _AT_HOME = int(VehicleFlags.OFFBOARD), int(VehicleFlags.AT_HOME)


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
    endpoint:
        Its end of the transport to the coordinator.
    idle_timeout_s:
        Time without a task after which the default tree runs.
    is_free:
        Whether a point is in free space (for the return-home hover point).
    log:
        Event sink, ``log(t_s, type, agent=..., task=..., **data)``: the mission's record of what
        the agent did (not a channel to the coordinator).
    heartbeat_period_s:
        0: a heartbeat every step (in process, where it costs nothing). Otherwise at least one
        every ``heartbeat_period_s`` of mission time, and one whenever the agent's task, queue,
        state, tree, command, applied ``seq`` or vehicle flags change, and when contact returns.
    """

    def __init__(
        self,
        spec: Agent,
        vehicle: VehicleBackend,
        planner: Planner,
        endpoint: Endpoint,
        *,
        idle_timeout_s: float,
        is_free: Callable[[Vec3], bool],
        log: LogFn,
        heartbeat_period_s: float = 0.0,
    ) -> None:
        self.spec = spec
        self.name = spec.name
        self.vehicle = vehicle
        self.planner = planner
        self.endpoint = endpoint
        self.idle_timeout_s = idle_timeout_s
        self.task: TaskInfo | None = None
        self.queue: list[TaskInfo] = []
        self.failed = False
        self.command: AgentCommand | None = None
        """The operator command in force (None: the agent follows its awards)."""
        self.finished: list[tuple[str, float]] = []
        self.repeat_finished = 0
        """How many of its last finished tasks each heartbeat repeats (a network that loses
        messages may lose a Finished report; in one process none is lost, and none repeated)."""
        self._reports: list[Started | Finished] = []
        self._last_seq = 0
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
        self._tree = ""
        self._in_contact = True
        self.heartbeat_period_s = heartbeat_period_s
        self._beat: tuple[Any, ...] | None = None
        self._beat_s = -math.inf
        self.distance_m: Callable[[], float | None] = vehicle.odometer_m
        """The distance the vehicle has flown [m], as heartbeats report it (default its odometer;
        an agent process that integrates its track sets its own)."""
        self._bids = PlannerCostOracle(planner)
        self.pool = AgentPool(planner, spec.capabilities)
        self._bidder = AgentState(name=spec.name, position_m=spec.start_m)
        self.primitives = AgentPrimitives(
            vehicle,
            planner,
            goal_m=lambda: None if self.task is None else self.task.location_m,
            home_fallback_m=spec.start_m,
            takeoff_height_m=spec.takeoff_height_m,
            # "At" a point means where the vehicle's own goto counts as arrived: exactly there
            # for the simulator, within its position tolerance for PX4.
            tolerance_m=vehicle.arrival_tolerance_m,
            is_free=is_free,
        )
        self.registry = PrimitiveRegistry()
        self.primitives.register(self.registry)
        self.registry.register_condition("has_task", lambda: self.task is not None)
        self.registry.register_condition("idle_timeout_elapsed", self.idle_timeout_elapsed)
        check_bindings(spec.library, self.registry, agent=self.name)
        self._runners: dict[str, TreeRunnerLike] = {}
        endpoint.set_handler(self.handle)

    # -- what the agent knows of itself -------------------------------------------------------
    @property
    def in_contact(self) -> bool:
        """Whether the agent can reach the coordinator (its transport's link, read each step)."""
        return self._in_contact

    def position_m(self) -> Vec3:
        return self.vehicle.position_m()

    def bid_lengths_m(self, goals_m: Sequence[Vec3]) -> np.ndarray:
        """Path lengths [m] from where the agent is to each goal; ``inf`` where unreachable.

        Each length is one lookup in the planner's cached cost-to-go field of that goal; a goal
        the planner refuses (in rock, outside the map) cannot be bid on.
        """
        return self._bids.point_lengths([self.position_m()], goals_m)[0]

    def idle_timeout_elapsed(self) -> bool:
        if self.task is not None:
            return False
        if self.command is AgentCommand.RETURN_HOME:
            return True
        # Out of contact the agent heads home at once: home is where the radio link is.
        return not self.in_contact or self._now_s - self._idle_since_s >= self.idle_timeout_s

    def state(self) -> str:
        """A short human-readable state for live progress."""
        v = self.vehicle
        if self.failed:
            return "failed"
        if self.command is AgentCommand.HOLD:
            return "holding"
        if self.task is not None:
            if self._dwell_start_s is not None:
                return "inspecting"
            return "to task" if v.is_flying() else "taking off"
        if v.is_flying():
            if self.command is AgentCommand.LAND:
                return "landing"
            return "returning" if self._default_active else "hovering"
        return "landed"

    # -- messages from the coordinator --------------------------------------------------------
    def handle(self, message: Message) -> None:
        """Act on one message from the coordinator (the endpoint calls it as it arrives)."""
        if self.failed:
            return
        if isinstance(message, Announce):
            self._bid(message)
        elif isinstance(message, Award | Cancel | Command):
            if message.agent != self.name or message.seq <= self._last_seq:
                return  # not ours, or a repeated or late one: already applied
            self._last_seq = message.seq
            if isinstance(message, Award):
                self._award(message.queue)
            elif isinstance(message, Cancel):
                self._cancel(message.task)
            else:
                self._command(message.command)

    @property
    def last_seq(self) -> int:
        """The sequence number of the last award, cancel or command applied."""
        return self._last_seq

    def adopt_seq(self, seq: int) -> None:
        """Ignore from now on every award, cancel or command not newer than ``seq`` (a joining
        agent process learns where its coordinator's numbering stands)."""
        self._last_seq = max(self._last_seq, seq)

    def _bid(self, announce: Announce) -> None:
        """Lengths to the announced tasks the agent may do (every one, or its cheapest
        ``best``), and to the task it executes; nothing if the round keeps its task."""
        if not self.pool.apply(announce):
            return  # a change to a pool it missed: the coordinator sends it the whole pool
        lengths: dict[str, float] = {}
        if self.name not in announce.keep:
            lengths = self.pool.lengths_m(self.position_m(), announce.best, self.task)
        self.endpoint.send(
            Bid(round=announce.round, agent=self.name, lengths_m=lengths), COORDINATOR
        )

    def _award(self, queue: Sequence[TaskInfo]) -> None:
        """The agent's new ordered queue; the task in execution, if kept, is at its head."""
        # An award sent before the coordinator heard that a task was finished still names it
        # (the agent's Finished and the award crossed on the network): never fly it again.
        done = {tid for tid, _ in self.finished}
        queue = [t for t in queue if t.id not in done]
        ids = [t.id for t in queue]
        if self.task is not None and self.task.id not in ids:
            self._log(self._now_s, "preempted", agent=self.name, task=self.task.id)
            self._drop_current()
        self.queue = [t for t in queue if self.task is None or t.id != self.task.id]

    def _cancel(self, task_id: str) -> None:
        """The operator cancelled the task, or another agent finished it first."""
        self.queue = [t for t in self.queue if t.id != task_id]
        if self.task is not None and self.task.id == task_id:
            self._drop_current()

    def apply_local(self, command: AgentCommand, now_s: float) -> None:
        """A command from the agent's own process (its safe stop), outside the coordinator's
        numbering: the coordinator learns of it from the heartbeats, which carry it."""
        self._now_s = now_s
        self._command(command)

    def _command(self, command: AgentCommand) -> None:
        self._dirty = True
        self._log(self._now_s, "command", agent=self.name, command=command.value)
        if command is AgentCommand.RESUME:
            self.command = None
            return
        self.command = command
        if command in _DROPPING:
            # The task and queue go back to the auction: the next heartbeat no longer holds them.
            self.queue = []
            if self.task is not None:
                self._drop_current()
        elif command is AgentCommand.EXCLUDE:
            self.queue = []  # back to the pool; the task in execution is finished
        elif command is AgentCommand.HOLD:
            self.primitives.halt_motion()

    def restore_clock(self, now_s: float, *, flying: bool) -> None:
        """A resumed mission at ``now_s``: idle since now, no landing to report for the restart."""
        self._now_s = self._idle_since_s = now_s
        self._was_flying = flying
        self._dirty = True

    def _drop_current(self) -> None:
        # What the tree reads changed; a new queue alone does not count: the next step takes
        # its head before the tree is ticked, and the new task is in the tick's signature.
        self._dirty = True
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
        if reason == "scripted":
            self.vehicle.fail()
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
        v = self.vehicle
        moving = v.busy()
        if moving is None:
            return None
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
        """One tick of the agent at mission time ``now_s``, then its reports and heartbeat."""
        if self.failed:
            return
        self._now_s = now_s
        self._in_contact = self.endpoint.in_contact()
        # A vehicle that left our control unasked (failsafe, mode change, RC override) ends the
        # agent: it stops speaking, so the coordinator's lost-agent policy takes over its task.
        fault = self.vehicle.fault()
        if fault is not None:
            self.fail(now_s, fault)
            return
        if self.command is AgentCommand.HOLD:
            pass  # hovering in place (commanded on the hold); the tree waits for resume
        elif self.command is AgentCommand.LAND:
            self.vehicle.land()
        else:
            self._tick(now_s)
        self._note_transitions(now_s)
        if self.in_contact:
            reported = bool(self._reports)
            for report in self._reports:
                self.endpoint.send(report, COORDINATOR)
            self._reports.clear()
            beat = self.heartbeat()
            if self._beat_due(beat, now_s, force=reported):
                self.endpoint.send(beat, COORDINATOR)
        else:
            self._beat = None  # contact comes back with a heartbeat at once

    def _beat_due(self, beat: Heartbeat, now_s: float, *, force: bool) -> bool:
        if self.heartbeat_period_s <= 0:
            return True
        key = (
            beat.state,
            beat.executing,
            beat.queue,
            beat.tree_type,
            beat.tree,
            beat.command,
            beat.seq,
            beat.flags,
            beat.finished,
        )
        if force or key != self._beat or now_s - self._beat_s >= self.heartbeat_period_s - 1e-9:
            self._beat, self._beat_s = key, now_s
            return True
        return False

    def _tick(self, now_s: float) -> None:
        if self.task is None and self.queue:
            self.task = self.queue.pop(0)
            # The same task given back (after a land or a preemption) is planned afresh: the old
            # path starts where the vehicle was then, and flying on along it can cross rock.
            self.primitives.forget_task_path()
            self._dwell_start_s = None
            self._default_active = False
            self._log(now_s, "started", agent=self.name, task=self.task.id)
            self._reports.append(
                Started(agent=self.name, task=self.task.id, t_s=now_s, seq=self._last_seq)
            )
        sig = self._signature()
        if self._dirty or sig is None or sig != self._last_signature:
            self._dirty = False
            self._default_active = self.task is None and self.idle_timeout_elapsed()
            if self.task is None and not self._default_active and self.vehicle.is_flying():
                self.vehicle.hold()  # waiting for an award: hover in place
            runner = self._runner()
            self._last_outcome = runner.tick()
            self._tree = runner.snapshot()
            after = self._signature()
            # Only a tick that changed nothing is known to repeat itself (a halt that ran after
            # a new command, for one, leaves work for the next tick).
            self._last_signature = after if after == sig else None
        if self.task is not None and self._last_outcome is Outcome.SUCCESS:
            self._dwell(now_s)

    def heartbeat(self) -> Heartbeat:
        """The agent's whole state, as the coordinator hears it."""
        return Heartbeat(
            agent=self.name,
            t_s=self._now_s,
            position_m=self.position_m(),
            state=self.state(),
            executing=None if self.task is None else self.task.id,
            queue=tuple(t.id for t in self.queue),
            battery=self.vehicle.battery_fraction(),
            tree_type=self._task_type,
            tree=self._tree,
            command=self.command,
            seq=self._last_seq,
            distance_m=self.distance_m(),
            flags=self.flags(),
            finished=tuple(self.finished[-self.repeat_finished :]) if self.repeat_finished else (),
        )

    def flags(self) -> VehicleFlags:
        """The vehicle's state as a heartbeat carries it."""
        # Bits summed as ints and the member looked up: five enum ``|=`` an agent step were a
        # tenth of its heartbeat's cost.
        v = self.vehicle
        bits = (
            (_FLYING if v.is_flying() else 0)
            | (_LANDED if v.is_landed() else 0)
            | (_ARMED if v.is_armed() else 0)
            | (_OFFBOARD if v.in_offboard() else 0)
            | (_AT_HOME if self.primitives.at_home() else 0)
        )
        return _FLAGS[bits]

    def home_m(self) -> Vec3:
        """Where the agent's default behaviour brings it (its vehicle's home, else its start)."""
        return self.primitives.home_m()

    def _dwell(self, now_s: float) -> None:
        assert self.task is not None
        if self._dwell_start_s is None:
            self._dwell_start_s = now_s
            self.vehicle.hold()
            self._log(now_s, "arrived", agent=self.name, task=self.task.id)
        if now_s - self._dwell_start_s + 1e-9 >= self.task.dwell_s:
            tid = self.task.id
            self.finished.append((tid, now_s))
            self._reports.append(Finished(agent=self.name, task=tid, t_s=now_s))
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
