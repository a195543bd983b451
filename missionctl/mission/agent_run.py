"""One agent on its own machine: ``missionctl agent``'s loop around a :class:`MissionAgent`.

The agent is the very :class:`~missionctl.mission.agent.MissionAgent` of a dry run, with its own
planner on its own copy of the map and its own vehicle; only its transport (a network's), its
clock and this loop differ. :class:`AgentRun`:

1. joins the coordinator: sends :class:`~missionctl.protocol.Join` every ``join_every_s`` of wall
   time until a :class:`~missionctl.protocol.Welcome` for this process comes back, and again
   whenever a beacon shows a coordinator it has not joined (a restarted one). A welcome says
   where the coordinator's sequence numbers stand (older messages are ignored) and, for a
   process started anew mid-mission, where its vehicle was: a simulated vehicle, which died with
   the old process, starts again there (a real one is where it is);
2. follows the mission clock: mission time is the coordinator's, from its welcome and beacons
   (the least delayed of the recent ones), at the coordinator's time scale; it starts with the
   first beacon;
3. steps: the vehicle (a simulated one integrates up to now), then the agent, which ticks its
   trees, reports and sends heartbeats (at ``heartbeat_timeout_s / 5`` and on every change);
4. out of contact (no message from the coordinator for ``heartbeat_timeout_s`` of mission time)
   the agent finishes its current task, then behaves as in a dry run (home and land); contact
   comes back with a heartbeat of its whole state;
5. ends once the coordinator says the mission is over and the vehicle is on the ground, or on a
   stop (:meth:`stop`: the mission's stop action, done here without the coordinator).

Everything the agent does goes to its own event log (:attr:`AgentRun.log`), with every award,
cancel and command it applied or ignored as stale; :meth:`AgentRun.summary` is its own report.
"""

from __future__ import annotations

import math
import secrets
import time
from collections import deque
from typing import Any

from missionctl.errors import MissionError
from missionctl.mission.agent import MissionAgent
from missionctl.mission.events import EventLog
from missionctl.protocol import (
    COORDINATOR,
    AgentCommand,
    Award,
    Beacon,
    Cancel,
    Command,
    Join,
    Message,
    VehicleFlags,
    Welcome,
)
from missionctl.transport.base import Endpoint

__all__ = ["AgentRun", "SyncedClock"]

#: How many recent clock samples the least delayed one is taken from.
_CLOCK_SAMPLES = 30
#: How many of its last finished tasks each heartbeat repeats: out of contact an agent finishes
#: one task and goes home, so a Finished report lost on the network is among the last few.
REPEAT_FINISHED = 8


class SyncedClock:
    """Mission time as the coordinator keeps it, from the times its messages carry.

    A message stamped with mission time ``t_s`` and received when this machine's monotonic clock
    reads ``w`` gives an estimate ``w * scale - t_s`` of the offset between the two; network
    delay only makes it larger, so the smallest of the recent estimates is the best. The clock
    never runs backwards (a coordinator restarted on its journal, whose clock was behind, only
    holds it still until it catches up).
    """

    def __init__(self) -> None:
        self.time_scale = 1.0
        self._samples: deque[float] = deque(maxlen=_CLOCK_SAMPLES)
        self._last = 0.0

    @property
    def started(self) -> bool:
        return bool(self._samples)

    def reset(self, time_scale: float) -> None:
        """A new coordinator: forget what the old one's messages said."""
        self.time_scale = time_scale
        self._samples.clear()

    def heard(self, t_s: float) -> None:
        """A message stamped with mission time ``t_s`` arrived now."""
        self._samples.append(time.monotonic() * self.time_scale - t_s)

    def now_s(self) -> float:
        if not self._samples:
            return self._last
        now = time.monotonic() * self.time_scale - min(self._samples)
        self._last = max(self._last, now)
        return self._last

    def sleep_until(self, t_s: float) -> None:
        remaining = (t_s - self.now_s()) / self.time_scale
        if remaining > 0:
            time.sleep(remaining)


class AgentRun:
    """One agent process's loop (see the module).

    Parameters
    ----------
    agent:
        The agent, built on its own vehicle, planner and ``endpoint`` (its
        :attr:`~missionctl.mission.agent.MissionAgent.log` should be :attr:`log`'s ``append``).
    endpoint:
        Its end of the network transport.
    heartbeat_timeout_s:
        The mission's ``auction.heartbeat_timeout_s``: out of contact after this much mission
        time without the coordinator.
    log:
        The agent's own event log.
    dt_s:
        Mission seconds between steps.
    local_time_scale:
        The time scale this process's vehicle runs at (a PX4 keeps its own time: 1), or None
        when it follows the coordinator's (a simulated vehicle). A welcome at another scale is
        refused (:class:`MissionError`).
    restore_vehicle:
        Whether a welcome that says where the vehicle was puts it back there (a simulated
        vehicle that died with an earlier process).
    join_every_s:
        Wall seconds between joins until welcomed.
    """

    def __init__(
        self,
        agent: MissionAgent,
        endpoint: Endpoint,
        *,
        heartbeat_timeout_s: float,
        log: EventLog,
        dt_s: float = 0.2,
        local_time_scale: float | None = None,
        restore_vehicle: bool = False,
        join_every_s: float = 1.0,
    ) -> None:
        self.agent = agent
        self.name = agent.name
        self.endpoint = endpoint
        self.log = log
        self.dt_s = dt_s
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.local_time_scale = local_time_scale
        self.restore_vehicle = restore_vehicle
        self.join_every_s = join_every_s
        self.clock = SyncedClock()
        self.incarnation = secrets.randbits(62)
        self.coordinator: int | None = None
        """The incarnation of the coordinator this process joined (None: not welcomed)."""
        self.mission_state = "waiting"
        self.done = False
        self.stop_action: str | None = None
        self.applied: list[tuple[int, str]] = []
        """Every award, cancel and command applied: (seq, kind), in order."""
        self.ignored: list[tuple[int, str]] = []
        """Every one ignored as repeated or late: (seq, kind)."""
        self._welcomes = 0
        self._contact = True
        self._rejoin = False
        self._joined_at = -math.inf
        self._beat_at = -math.inf
        self._last_step_s: float | None = None
        self._land_at_s: float | None = None
        agent.heartbeat_period_s = heartbeat_timeout_s / 5
        agent.repeat_finished = REPEAT_FINISHED
        endpoint.set_handler(self._handle)
        self._contact_timeout(1.0)

    # -- messages -----------------------------------------------------------------------------
    def _contact_timeout(self, time_scale: float) -> None:
        self.endpoint.set_contact_timeout(self.heartbeat_timeout_s / time_scale)

    def _handle(self, message: Message) -> None:
        if isinstance(message, Welcome):
            self._welcome(message)
        elif isinstance(message, Beacon):
            self._beacon(message)
        elif isinstance(message, Award | Cancel | Command):
            if self.coordinator is None or message.agent != self.name:
                return  # not joined yet (the welcome says which numbers are stale), or not ours
            kind = type(message).__name__.lower()
            fresh = message.seq > self.agent.last_seq
            (self.applied if fresh else self.ignored).append((message.seq, kind))
            if not fresh:
                self.log.append(
                    self.clock.now_s(), "stale_ignored", agent=self.name, seq=message.seq, kind=kind
                )
            self.agent.handle(message)
        else:
            # An announce needs no welcome: the coordinator that counts this agent in may send
            # its first round before the welcome gets through (Zenoh may not know yet where this
            # process's subscription is and drop it; the join is sent again a second later).
            self.agent.handle(message)

    def _welcome(self, message: Welcome) -> None:
        if message.agent != self.name or message.incarnation != self.incarnation:
            return  # another process's welcome (ours has our incarnation)
        if message.coordinator == self.coordinator:
            return  # a welcome repeated
        if self.local_time_scale is not None and not math.isclose(
            message.time_scale, self.local_time_scale
        ):
            raise MissionError(
                f"agent '{self.name}': the coordinator runs at time scale {message.time_scale:g}, "
                f"this agent's vehicle at {self.local_time_scale:g}"
            )
        self._welcomes += 1
        self.coordinator, self._rejoin = message.coordinator, False
        self.clock.reset(message.time_scale)
        self._contact_timeout(message.time_scale)
        if message.t_s is not None:
            self.clock.heard(message.t_s)
        self.agent.adopt_seq(message.seq)
        first = self._welcomes == 1
        if first and self.restore_vehicle and message.position_m is not None:
            flying = bool(message.flags & VehicleFlags.FLYING)
            self.agent.vehicle.restore_state(
                position_m=message.position_m,
                home_m=self.agent.spec.start_m,
                flying=flying,
                armed=bool(message.flags & VehicleFlags.ARMED),
                offboard=bool(message.flags & VehicleFlags.OFFBOARD),
            )
            self.agent.restore_clock(self.clock.now_s(), flying=flying)
        self.log.append(
            self.clock.now_s(),
            "welcomed",
            agent=self.name,
            coordinator=message.coordinator,
            seq=message.seq,
            restored=first and message.position_m is not None and self.restore_vehicle,
        )

    def _beacon(self, message: Beacon) -> None:
        if message.coordinator != self.coordinator:
            self._rejoin = True  # a coordinator we have not joined (a restarted one): join it
            return
        self.clock.heard(message.t_s)
        self.mission_state = message.state

    # -- the loop -----------------------------------------------------------------------------
    def step(self) -> None:
        """Deliver what arrived, join if need be, and step the vehicle and agent if started."""
        self.endpoint.poll()
        wall = time.monotonic()
        joining = self.coordinator is None or self._rejoin
        if joining and wall - self._joined_at >= self.join_every_s:
            self._joined_at = wall
            self.endpoint.send(Join(self.name, self.incarnation, self.agent.last_seq), COORDINATOR)
        agent = self.agent
        if agent.failed:
            self._say_failed(wall)
            return
        if not self.clock.started:
            if self.coordinator is not None and wall - self._beat_at >= 1.0:
                self._beat_at = wall  # waiting for the start: seen, on the ground
                self.endpoint.send(agent.heartbeat(), COORDINATOR)
            return
        now = self.clock.now_s()
        contact = self.endpoint.in_contact()
        if contact != self._contact:
            self._contact = contact
            self.log.append(now, "contact_restored" if contact else "contact_lost", agent=self.name)
        if self._last_step_s is not None:
            agent.vehicle.advance(max(0.0, now - self._last_step_s))
        self._last_step_s = now
        if self._land_at_s is not None and now >= self._land_at_s:
            self._land_at_s = None
            agent.apply_local(AgentCommand.LAND, now)
        agent.step(now)
        self.done = self._over()

    def _say_failed(self, wall: float) -> None:
        if wall - self._beat_at >= 1.0 and self.endpoint.in_contact():
            self._beat_at = wall  # its last words: the coordinator need not wait for a timeout
            self.endpoint.send(self.agent.heartbeat(), COORDINATOR)
        self.done = self.mission_state in ("finished", "aborted") or self.stop_action is not None

    def _over(self) -> bool:
        v = self.agent.vehicle
        down = v.is_landed() and not v.is_armed()
        if self.stop_action is not None:
            return down and self._land_at_s is None
        return self.mission_state in ("finished", "aborted") and down

    def sleep(self) -> None:
        """Wait until the next step is due (a short wall wait before the mission starts)."""
        if not self.clock.started:
            time.sleep(0.05)
            return
        assert self._last_step_s is not None
        self.clock.sleep_until(self._last_step_s + self.dt_s)

    def run(self) -> dict[str, Any]:
        """Step until :attr:`done`; the summary."""
        while not self.done:
            self.step()
            if self.done:
                break
            self.sleep()
        return self.summary()

    def stop(self, action: str, *, hold_s: float = 0.0) -> None:
        """Bring the vehicle down without the coordinator: ``return_home``, ``land`` or
        ``hold_then_land`` (the mission's ``stop.action``); the run is done once it is down."""
        if action == self.stop_action:
            return
        self.stop_action = action
        now = self.clock.now_s()
        self.log.append(now, "agent_stopped", agent=self.name, action=action)
        command = {
            "return_home": AgentCommand.RETURN_HOME,
            "land": AgentCommand.LAND,
            "hold_then_land": AgentCommand.HOLD,
        }[action]
        self._land_at_s = now + hold_s if action == "hold_then_land" else None
        self.agent.apply_local(command, now)
        if not self.clock.started:
            self.done = True  # never flew: nothing to bring down

    def summary(self) -> dict[str, Any]:
        """The agent's own report: what it finished, what it applied and ignored, its traffic."""
        agent = self.agent
        return {
            "agent": self.name,
            "incarnation": self.incarnation,
            "t_s": round(self.clock.now_s(), 3),
            "mission_state": self.mission_state,
            "stop_action": self.stop_action,
            "failed": agent.failed,
            "finished": [[tid, round(t, 3)] for tid, t in agent.finished],
            "started": [e.task for e in self.log.of_type("started")],
            "applied": [list(a) for a in self.applied],
            "ignored": [list(a) for a in self.ignored],
            "distance_m": round(agent.distance_m() or 0.0, 3),
            "dropped": self.endpoint.dropped(),
            "events": [e.to_json() for e in self.log],
        }
