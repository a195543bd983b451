"""The coordinator's links to agents on their own machines: joins, beacons, acknowledgements.

In process (a synchronous transport) a message is delivered before ``send`` returns, or lost on a
link that is down, and nothing is ever in flight. Between machines a message can be late,
repeated or lost, and what an agent says it holds may predate what it was told. So, on an
asynchronous transport:

Joins
    An agent process sends :class:`~missionctl.protocol.Join` when it starts, and again when it
    hears a coordinator it has not joined. The coordinator answers with a
    :class:`~missionctl.protocol.Welcome` (the mission clock, the time scale, where its sequence
    numbers stand). A process with a new incarnation is a restarted one that lost its task and
    queue: it gets them back in an award, with the task it was executing (also one the
    coordinator had assumed done when it lost the agent: that agent never finished it).
Acknowledgements
    Every award, cancel and command stays in the agent's outbox until a heartbeat says the agent
    applied it (its ``seq``). A heartbeat that has not seen everything sent is *stale*: what it
    says the agent holds is not reconciled (the messages in flight change it), and the outbox is
    sent again, at most once every ``resend_after_s``; the agent ignores what it already applied.
    A resumed coordinator, whose numbering started again from 0, takes the agent's.
Beacons
    The coordinator broadcasts a :class:`~missionctl.protocol.Beacon` every ``beacon_period_s``:
    agents follow the mission clock from it, and count themselves out of contact when they have
    heard nothing for ``heartbeat_timeout_s``.
"""

from __future__ import annotations

import secrets
from typing import TYPE_CHECKING

from missionctl.protocol import (
    AgentCommand,
    Award,
    Beacon,
    Cancel,
    Command,
    Join,
    TaskInfo,
    Welcome,
)
from missionctl.transport.base import BROADCAST

if TYPE_CHECKING:
    from missionctl.mission.coordinator import Coordinator

__all__ = ["FleetLinks"]

#: Commands after which an agent holds nothing.
_DROPPING = (AgentCommand.RETURN_HOME, AgentCommand.LAND)


class FleetLinks:
    """The coordinator's bookkeeping of agents over an asynchronous transport (see the module).

    ``time_scale`` (mission seconds per wall second) and ``started`` (whether the mission clock
    runs) are told to joining agents; the session sets them.
    """

    def __init__(
        self,
        coordinator: Coordinator,
        *,
        resend_after_s: float,
        beacon_period_s: float,
        incarnation: int | None = None,
    ) -> None:
        self.coordinator = coordinator
        self.resend_after_s = resend_after_s
        self.beacon_period_s = beacon_period_s
        self.incarnation = incarnation if incarnation is not None else secrets.randbits(62)
        self.time_scale = 1.0
        self.started = False
        self.state = "running"
        """The mission's state, as beacons tell it (the session keeps it up to date)."""
        self._next_beacon_s = 0.0

    # -- messages out -------------------------------------------------------------------------
    def sent(self, name: str, message: Award | Cancel | Command) -> None:
        """Keep ``message`` until the agent acknowledges it."""
        self.coordinator.views[name].outbox.append(message)

    def beacon(self, now_s: float) -> None:
        """Broadcast a beacon if one is due."""
        if now_s + 1e-9 < self._next_beacon_s:
            return
        self._next_beacon_s = now_s + self.beacon_period_s
        self.coordinator.endpoint.send(Beacon(self.incarnation, now_s, self.state), BROADCAST)

    # -- messages in --------------------------------------------------------------------------
    def heard(self, name: str, seq: int, now_s: float) -> bool:
        """The agent says it applied everything up to ``seq``: whether it has seen all we sent.

        If not, what it sent is stale, and the outbox goes again (at most every
        ``resend_after_s``).
        """
        view = self.coordinator.views[name]
        if seq > view.seq:
            view.seq = seq  # a resumed coordinator: the agent's numbering goes on
        if seq > view.acked_seq:
            view.acked_seq = seq
            view.outbox = [m for m in view.outbox if m.seq > seq]
        if seq >= view.seq:
            return True
        if view.outbox and now_s - view.resent_s >= self.resend_after_s - 1e-9:
            view.resent_s = now_s
            for message in view.outbox:
                self.coordinator.endpoint.send(message, name)
        return False

    def will_drop(self, name: str, task_id: str, seq: int) -> bool:
        """Whether a message sent to the agent after ``seq`` takes ``task_id`` from it."""
        for m in self.coordinator.views[name].outbox:
            if m.seq <= seq:
                continue
            if isinstance(m, Award) and all(t.id != task_id for t in m.queue):
                return True
            if isinstance(m, Cancel) and m.task == task_id:
                return True
            if isinstance(m, Command) and m.command in _DROPPING:
                return True
        return False

    def join(self, message: Join, now_s: float) -> None:
        """Welcome an agent process; a restarted one gets its task and queue back."""
        c = self.coordinator
        name = message.agent
        view = c.views[name]
        restarted = view.incarnation is not None and view.incarnation != message.incarnation
        first = view.incarnation is None
        if message.seq > view.seq:
            view.seq = message.seq
        if restarted or first:
            # The new process applied nothing we sent its predecessor: nothing to acknowledge;
            # and it counts its distance from 0.
            view.outbox, view.acked_seq = [], view.seq
            view.distance_m = None
        view.incarnation, view.joined = message.incarnation, True
        heard_before = view.state != "unknown"
        c.endpoint.send(
            Welcome(
                agent=name,
                incarnation=message.incarnation,
                coordinator=self.incarnation,
                t_s=now_s if self.started else None,
                time_scale=self.time_scale,
                seq=view.seq,
                position_m=view.position_m if heard_before else None,
                flags=view.flags,
            ),
            name,
        )
        if first or restarted:
            c.log.append(
                now_s if self.started else 0.0,
                "agent_joined",
                agent=name,
                restarted=restarted,
            )
        if restarted:
            self._queue_back(name, now_s)

    def _queue_back(self, name: str, now_s: float) -> None:
        c = self.coordinator
        view = c.views[name]
        mine = [r for r in c.tasks.values() if r.agent == name]
        head = [r for r in mine if r.status == "executing"]
        # Assumed done because the agent was lost; it was not done: the process that held it
        # died with it.
        head += [r for r in mine if r.status == "assumed_done" and r.finished_s is None]
        order = {tid: k for k, tid in enumerate(view.queue)}
        queued = sorted(
            (r for r in mine if r.status == "queued"),
            key=lambda r: order.get(r.task.id, len(order)),
        )
        for rec in head:
            if rec.status == "assumed_done":
                c.log.append(now_s, "unassigned", task=rec.task.id, agent=name, reason="restarted")
            rec.status = "queued"
        queue = head + queued
        view.executing, view.queue = None, tuple(r.task.id for r in queue)
        if queue:
            c.mark_changed()
            c.send_award(name, tuple(TaskInfo.of(r.task) for r in queue))
