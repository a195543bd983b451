"""The coordinator: the task pool, auction rounds, heartbeats, lost agents and reallocation.

The coordinator sees the agents only through the messages its transport endpoint receives
(:mod:`missionctl.protocol`), and reaches them only by sending messages.

Round timing
    A round is due every ``1 / auction.rate_hz`` seconds of mission time (on a fixed cadence
    from t = 0) and, in addition, when a task is added, finished, cancelled or given back to the
    pool, or an agent is heard again: at once, unless another round asked for by such an event
    was held less than :data:`EVENT_ROUND_GAP_S` ago (or the period, if shorter); then once that
    gap has passed. The gap coalesces bursts: an operator adding 20 tasks a second, or a fleet
    finishing tasks every few steps, gets one round a second that sees them all, rather than a
    round at every step that re-announces every open task to every agent; a task added is still
    awarded within one round of the cadence. Periodic rounds do not count against the gap, so a
    lone event right after one is still answered at once. A round with nothing to announce, or no
    agent to bid, is not held and not counted. The announce is broadcast; an agent that hears it
    answers with a bid (possibly empty). On a synchronous transport (in process) every bid has
    arrived when the broadcast returns, and the round closes at once; otherwise it closes when
    every agent in the auction has bid, or after ``bid_timeout_s``.

Who bids
    The agents that answered the announce, and are neither lost nor taken out of the auction by
    an operator command. Their bids are their own path lengths (:mod:`missionctl.mission.agent`).

Lost agents
    An agent whose heartbeat has not been heard for ``auction.heartbeat_timeout_s`` is *lost*
    (``agent_lost``); the coordinator cannot tell a failed agent from one out of radio range. Its
    queued, not-started tasks go back to the pool at once. The task it was executing follows
    ``auction.reallocation``:

    ``assume_done``
        The reference field test's policy: the task is closed as ``assumed_done`` and never
        announced again. The report keeps ``finished_s: null`` for it unless the agent comes back
        and reports it finished (then the real time is kept). The "finished exactly once"
        invariant therefore reads: every task is finished exactly once, or is assumed done and
        finished at most once (by the agent that held it).
    ``reassign``
        After ``auction.reallocation.timeout_s`` more seconds without the agent, the task is
        announced again (``reassigned``) and another agent finishes it. If the first agent comes
        back and finishes it first, the other is told to drop it, so it is still finished once.

Agents on other machines
    On an asynchronous transport, :class:`~missionctl.mission.links.FleetLinks` adds joins,
    beacons and acknowledgements (see there), and the coordinator reconciles what an agent says it
    holds only once the agent has seen every message sent to it. Then a task that the agent holds
    but the coordinator gives to another agent, or has closed, is settled at once: the agent that
    already flies to it keeps it (the other is told to drop it, reason ``taken``), otherwise the
    agent is told to drop it. So no task is ever executed by two agents on one award.

The operator's requests (:mod:`missionctl.mission.operator`) act on the same state.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from missionctl.allocation.oracle import CostOracle
from missionctl.allocation.policy import AllocationPolicy
from missionctl.allocation.round import RoundResult, run_round
from missionctl.allocation.state import AgentState, agent_state, task_state
from missionctl.mission.bidding import BidOracle
from missionctl.mission.events import EventLog
from missionctl.mission.links import FleetLinks
from missionctl.mission.pool import PoolIndex
from missionctl.mission.views import AgentView, TaskRecord
from missionctl.protocol import (
    AgentCommand,
    Announce,
    Award,
    Bid,
    Cancel,
    Command,
    Finished,
    Heartbeat,
    Join,
    Message,
    Started,
    TaskInfo,
)
from missionctl.spec.model import Agent, AuctionSettings, Task
from missionctl.transport.base import BROADCAST, Endpoint

__all__ = ["EVENT_ROUND_GAP_S", "Coordinator", "TaskRecord"]

#: The shortest time between a round and one that an event (an add, a finish...) asks for [s of
#: mission time]; periodic rounds keep their cadence.
EVENT_ROUND_GAP_S = 1.0


@dataclass
class _OpenRound:
    """A round announced and waiting for bids (never outlives a step on a synchronous link)."""

    number: int
    opened_s: float
    expected: frozenset[str]
    #: The tasks new to the pool in this announce (in pool order), and the pool's size.
    new: list[str] = field(default_factory=list)
    count: int = 0
    #: ``Announce.best``: 0, or how many bids each agent made (its cheapest).
    best: int = 0
    bids: dict[str, dict[str, float]] = field(default_factory=dict)


class Coordinator:
    """Auctioneer and bookkeeper of one mission.

    Parameters
    ----------
    settings:
        The mission's auction settings (rate, reallocation policy, timeouts, preempt).
    agents:
        The fleet as the mission document describes it (names, capabilities, speeds).
    policy:
        The allocation policy.
    task_oracle:
        Task-to-task path lengths (the coordinator's own planner), for policies that chain tasks;
        agent-to-task lengths are the agents' own bids.
    endpoint:
        The coordinator's end of the transport.
    synchronous:
        Whether the transport delivers a message before ``send`` returns (see the module doc).
    log:
        The mission's event log.
    bid_timeout_s:
        On an asynchronous transport, how long a round waits for bids [s]; also how long before
        unacknowledged messages are sent again.
    """

    def __init__(
        self,
        settings: AuctionSettings,
        agents: Sequence[Agent],
        *,
        policy: AllocationPolicy,
        task_oracle: CostOracle,
        endpoint: Endpoint,
        synchronous: bool,
        log: EventLog,
        bid_timeout_s: float = 1.0,
        log_bids: bool = False,
    ) -> None:
        self.settings = settings
        self.specs = {a.name: a for a in agents}
        self.policy = policy
        self.task_oracle = task_oracle
        self.endpoint = endpoint
        self.synchronous = synchronous
        self.log = log
        self.bid_timeout_s = bid_timeout_s
        self.log_bids = log_bids
        self.tasks: dict[str, TaskRecord] = {}
        self.rounds = 0
        self.paused = False
        self.aborted = False
        self.views = {a.name: AgentView(position_m=a.start_m, joined=synchronous) for a in agents}
        #: Joins, beacons and acknowledgements, on an asynchronous transport (else None).
        self.links: FleetLinks | None = None
        if not synchronous:
            self.links = FleetLinks(
                self,
                resend_after_s=bid_timeout_s,
                beacon_period_s=min(1.0, settings.heartbeat_timeout_s / 5),
            )
        self._period_s = 1.0 / settings.rate_hz if settings.rate_hz > 0 else math.inf
        self._next_round_s = 0.0
        self._round_due = False
        self._gap_s = min(EVENT_ROUND_GAP_S, self._period_s)
        self._last_event_round_s = -math.inf
        self._announced = 0
        self._open: _OpenRound | None = None
        # Bumped by every change to the pool: a heartbeat that repeats the last one while the
        # pool stands still has nothing to reconcile (the agents send one every step).
        self._version = 0
        self._reconciled: dict[str, tuple[int, str | None, tuple[str, ...]]] = {}
        self._index = PoolIndex()
        # The last announce's number and pool, and the last round each agent bid in: the next
        # announce sends the difference to the agents that have that pool, the pool to others.
        self._last_pool: set[str] = set()
        self._last_number = 0
        self._answered: dict[str, int] = {}

    def restore_views(self, now_s: float, *, lost: set[str]) -> None:
        """A resumed mission at ``now_s``: every agent heard now except those lost before, and
        the periodic rounds back on their cadence from t = 0."""
        for name, view in self.views.items():
            view.last_heard_s, view.lost = now_s, name in lost
        while self._next_round_s <= now_s + 1e-9:
            self._next_round_s += self._period_s
        self._round_due = True
        self.pool_changed()

    def pool_changed(self) -> None:
        """Say that the task pool was changed from outside (a restore): every agent's next
        heartbeat is reconciled against it, even one that repeats the last."""
        self._version += 1
        self._reconciled.clear()
        self._index.rebuild(self.tasks.values())
        self._last_pool, self._last_number = set(), 0

    @property
    def all_closed(self) -> bool:
        return not self._index.live

    # -- the task pool (the operator module checks requests before it calls these) ---------------
    def add_task(self, task: Task, now_s: float) -> None:
        self._version += 1
        rec = self.tasks[task.id] = TaskRecord(task=task, added_s=now_s)
        self._index.attach(rec)
        self.log.append(now_s, "task_added", task=task.id, location_m=list(task.location_m))
        self._round_due = True

    def cancel_task(self, task_id: str, now_s: float) -> None:
        rec = self.tasks[task_id]
        if rec.closed:
            return
        holder = rec.agent if rec.status in ("queued", "executing") else None
        self._version += 1
        rec.status = "cancelled"
        self.log.append(now_s, "task_cancelled", task=task_id, agent=holder)
        if holder is not None:
            self.send_cancel(holder, task_id, "cancelled")
        self._round_due = True

    def request_round(self) -> None:
        """Hold a round at the next step (the pool or the bidders changed)."""
        self._round_due = True

    def reopen(self, rec: TaskRecord) -> None:
        self._version += 1
        rec.status, rec.reassign_at_s = "open", None
        self._round_due = True

    def mark_changed(self) -> None:
        """The pool changed (outside a round): every agent's next heartbeat is reconciled."""
        self._version += 1

    # -- messages out -------------------------------------------------------------------------
    def _next_seq(self, name: str) -> int:
        view = self.views[name]
        view.seq += 1
        return view.seq

    def _send(self, name: str, message: Award | Cancel | Command) -> None:
        if self.links is not None:
            self.links.sent(name, message)
        self.endpoint.send(message, name)

    def send_cancel(self, name: str, task_id: str, reason: str) -> None:
        self._send(name, Cancel(name, self._next_seq(name), task_id, reason))

    def send_command(self, name: str, command: AgentCommand) -> None:
        self._send(name, Command(name, self._next_seq(name), command))

    def send_award(self, name: str, queue: tuple[TaskInfo, ...]) -> None:
        self._send(name, Award(name, self._next_seq(name), self.rounds, queue))

    # -- one step -----------------------------------------------------------------------------
    def listen(self, now_s: float, *, started: bool = False) -> None:
        """Before the mission starts, or after its end: welcome the agents that join and hear
        their heartbeats, but hold no round and lose no one; once ``started``, beacon."""
        self._receive(now_s)
        if not started:
            for view in self.views.values():
                view.last_heard_s = now_s  # nobody is lost before the start
        elif self.links is not None:
            self.links.beacon(now_s)

    def step(self, now_s: float) -> None:
        """Read messages, detect lost agents, reallocate, and hold a round if one is due."""
        self._receive(now_s)
        if self.links is not None:
            self.links.beacon(now_s)
        self._detect_lost(now_s)
        for tid in self._index.ordered(self._index.reassigning):
            rec = self.tasks[tid]
            if rec.reassign_at_s is not None and now_s >= rec.reassign_at_s and not rec.closed:
                self.log.append(now_s, "reassigned", task=rec.task.id, agent=rec.agent)
                self.reopen(rec)
        if self._open is not None and (
            self._open.expected <= self._open.bids.keys()
            or now_s >= self._open.opened_s + self.bid_timeout_s
        ):
            self._close(now_s)
        periodic = now_s + 1e-9 >= self._next_round_s
        if periodic:
            while self._next_round_s <= now_s + 1e-9:
                self._next_round_s += self._period_s
        asked = self._round_due and now_s + 1e-9 >= self._last_event_round_s + self._gap_s
        if (periodic or asked) and self._open is None:
            self._round_due = False
            self._announce(now_s)
            if self._open is not None and not periodic:
                self._last_event_round_s = now_s
            if self._open is not None and self.synchronous:
                self._receive(now_s)  # the bids, delivered while the announce was sent
                self._close(now_s)
        elif periodic:
            self._round_due = True  # a round is still open: hold the next one after it

    def _receive(self, now_s: float) -> None:
        for message in self.endpoint.receive():
            self._on_message(message, now_s)

    def _on_message(self, message: Message, now_s: float) -> None:
        if not isinstance(message, Heartbeat | Bid | Started | Finished | Join):
            return  # not for a coordinator
        if message.agent not in self.views:
            return  # a stranger's: nothing to do with this fleet
        if isinstance(message, Heartbeat):
            self._heartbeat(message, now_s)
        elif isinstance(message, Bid):
            if message.round > self._answered.get(message.agent, 0):
                self._answered[message.agent] = message.round
            if self._open is not None and message.round == self._open.number:
                self._open.bids[message.agent] = message.lengths_m
        elif isinstance(message, Started):
            self._started(message, now_s)
        elif isinstance(message, Finished):
            self._finished(message.agent, message.task, message.t_s, now_s)
        elif self.links is not None:
            self.links.join(message, now_s)

    def _started(self, message: Started, now_s: float) -> None:
        name, rec = message.agent, self.tasks.get(message.task)
        if self.links is None:
            if rec is not None and not rec.closed:
                self._version += 1
                rec.status, rec.agent, rec.reassign_at_s = "executing", name, None
            return
        self._heard(name, now_s)
        if self.links.will_drop(name, message.task, message.seq):
            return  # a message on its way takes the task from it before it gets far
        self._claim(name, message.task, executing=True, now_s=now_s)

    def _claim(self, name: str, task_id: str, *, executing: bool, now_s: float) -> None:
        """The agent, having seen every message sent to it, holds ``task_id`` (flies to it if
        ``executing``): settle it with the pool (the module's "Agents on other machines")."""
        rec = self.tasks.get(task_id)
        if rec is not None and rec.status == "assumed_done" and rec.agent == name:
            return  # it is finishing the task it was lost with: its report is welcome
        if rec is None or rec.closed:
            done = rec is not None and rec.status == "finished"
            self.send_cancel(name, task_id, "finished elsewhere" if done else "cancelled")
            return
        other = rec.agent if rec.agent != name and rec.status != "open" else None
        if other is not None and (rec.status == "executing" or not executing):
            self.log.append(now_s, "cancelled", agent=name, task=task_id, reason="taken")
            self.send_cancel(name, task_id, "taken")
            return
        if other is not None:
            self.log.append(now_s, "cancelled", agent=other, task=task_id, reason="taken")
            self.send_cancel(other, task_id, "taken")
        status = "executing" if executing else "queued"
        if (rec.status, rec.agent) != (status, name) and rec.status != "executing":
            self._version += 1
            rec.status, rec.agent, rec.reassign_at_s = status, name, None
            if rec.assigned_s is None:
                rec.assigned_s = now_s

    def _heard(self, name: str, now_s: float) -> None:
        view = self.views[name]
        view.last_heard_s = now_s
        if view.lost:
            view.lost = False
            self.log.append(now_s, "agent_recovered", agent=name)
            self._round_due = True

    def _heartbeat(self, hb: Heartbeat, now_s: float) -> None:
        name = hb.agent
        view = self.views[name]
        self._heard(name, now_s)
        inspecting = hb.state == "inspecting" and hb.executing is not None
        if not inspecting:
            view.inspecting_since_s = None
        elif view.inspecting_since_s is None or hb.executing != view.executing:
            view.inspecting_since_s = hb.t_s
        view.executing, view.queue, view.position_m = hb.executing, hb.queue, hb.position_m
        view.state, view.battery, view.tree_type, view.tree = (
            hb.state,
            hb.battery,
            hb.tree_type,
            hb.tree,
        )
        view.flags, view.distance_m = hb.flags, hb.distance_m
        for done_id, at_s in hb.finished:
            # A Finished report the network lost: the heartbeat repeats it.
            done = self.tasks.get(done_id)
            if done is not None and done.status not in ("finished", "cancelled"):
                self._finished(name, done_id, at_s, now_s)
        if self.links is not None and not self.links.heard(name, hb.seq, now_s):
            return  # it has not seen all we sent it: what it holds is about to change
        state = (self._version, hb.executing, hb.queue)
        if self._reconciled.get(name) == state:
            return  # the same holdings against the same pool: nothing can have changed
        held = {hb.executing, *hb.queue}
        for tid in self._index.ordered(self._index.held.get(name, ())):
            rec = self.tasks[tid]
            if rec.status in ("queued", "executing") and rec.task.id not in held:
                # The agent dropped it (it finished its task out of contact and let its queue go,
                # or an operator command sent it home).
                self.log.append(now_s, "unassigned", task=rec.task.id, agent=name, reason="dropped")
                self.reopen(rec)
            elif rec.task.id == hb.executing and rec.status == "open":
                self._version += 1
                rec.status, rec.reassign_at_s = "executing", None
        if self.links is not None:
            for k, held_id in enumerate((hb.executing, *hb.queue)):
                if held_id is not None:
                    self._claim(name, held_id, executing=k == 0, now_s=now_s)
        self._reconciled[name] = (self._version, hb.executing, hb.queue)

    def _finished(self, name: str, task_id: str, at_s: float, now_s: float) -> None:
        rec = self.tasks.get(task_id)
        if rec is None or (rec.status == "finished" and rec.agent == name):
            return  # unknown, or its own report again (a heartbeat repeated it first)
        if rec.status in ("finished", "cancelled"):
            self.log.append(now_s, "finish_ignored", agent=name, task=task_id, status=rec.status)
            return
        other = rec.agent if rec.agent != name and rec.status in ("queued", "executing") else None
        self._version += 1
        rec.status, rec.agent, rec.finished_s, rec.reassign_at_s = "finished", name, at_s, None
        data: dict[str, Any] = {} if at_s == now_s else {"finished_at_s": round(at_s, 3)}
        self.log.append(now_s, "finished", agent=name, task=task_id, **data)
        if other is not None:
            self.send_cancel(other, task_id, "finished elsewhere")
            self.log.append(now_s, "cancelled", agent=other, task=task_id, reason="finished")
        self._round_due = True

    def _detect_lost(self, now_s: float) -> None:
        timeout = self.settings.heartbeat_timeout_s
        for name, view in self.views.items():
            if view.lost or now_s - view.last_heard_s <= timeout:
                continue
            view.lost = True
            self._version += 1
            self.log.append(now_s, "agent_lost", agent=name, last_heard_s=view.last_heard_s)
            for tid in self._index.ordered(self._index.held.get(name, ())):
                rec = self.tasks[tid]
                if rec.status == "queued":
                    self.log.append(
                        now_s, "unassigned", task=rec.task.id, agent=name, reason="lost"
                    )
                    self.reopen(rec)
                elif rec.status == "executing":
                    if self.settings.reallocation == "assume_done":
                        rec.status = "assumed_done"
                        self.log.append(now_s, "assumed_done", task=rec.task.id, agent=name)
                    else:
                        rec.reassign_at_s = now_s + self.settings.reallocation_timeout_s

    # -- auction ------------------------------------------------------------------------------
    def in_auction(self, name: str) -> bool:
        """Whether the agent may bid: heard recently and not taken out by the operator."""
        view = self.views[name]
        return not view.lost and view.command is None

    def _pool(self, bidders: Sequence[str]) -> set[str]:
        """The round's pool: the open tasks and the bidders' tasks (queued or in execution)."""
        ids = set(self._index.open)
        for name in bidders:
            ids |= self._index.held.get(name, set())
        return ids

    def _executing(self, names: Sequence[str]) -> set[str]:
        """The tasks that ``names`` execute, in the coordinator's view of the pool."""
        held = self._index.held
        return {t for n in names for t in held.get(n, ()) if self.tasks[t].status == "executing"}

    def _keepers(self, names: Sequence[str]) -> tuple[str, ...]:
        """The agents whose bids a one-step policy will not use: their heartbeat and the pool
        agree that they execute a task (so the round keeps it with them)."""
        if self.policy.plans_queues or self.settings.preempt:
            return ()
        out = []
        for name in names:
            rec = self.tasks.get(self.views[name].executing or "")
            if rec is not None and rec.status == "executing" and rec.agent == name:
                out.append(name)
        return tuple(out)

    def _announce(self, now_s: float) -> None:
        if self.paused or self.aborted:
            return
        expected = [n for n in self.views if self.in_auction(n)]
        ids = self._pool(expected)
        if not self.settings.preempt:
            ids -= self._executing(expected)
        if not expected or not ids:
            return
        self._announced += 1
        number, index = self._announced, self._index
        base, last = self._last_number, self._last_pool
        new = ids - last
        # By the mission's size, not the pool's: a pool that shrinks as tasks are done would
        # switch back to a field per task when most fields were never computed.
        best = self.policy.bids_wanted(len(expected), len(self.tasks))
        keep = self._keepers(expected)
        self._open = _OpenRound(
            number, now_s, frozenset(expected), index.ordered(new), len(ids), best
        )
        stale = [n for n in expected if base == 0 or self._answered.get(n) != base]
        if len(stale) < len(expected):
            changed = index.ordered(new | (index.edited & ids))
            delta = Announce(
                number,
                tuple(TaskInfo.of(self.tasks[t].task) for t in changed),
                since=base,
                withdrawn=tuple(index.ordered(last - ids)),
                best=best,
                keep=keep,
            )
            self.endpoint.send(delta, BROADCAST)
        if stale:
            pool = tuple(TaskInfo.of(self.tasks[t].task) for t in index.ordered(ids))
            whole = Announce(number, pool, best=best, keep=keep)
            if len(stale) == len(expected):
                self.endpoint.send(whole, BROADCAST)
            else:
                for name in stale:
                    self.endpoint.send(whole, name)
        index.edited.clear()
        self._last_pool, self._last_number = ids, number

    def _close(self, now_s: float) -> None:
        assert self._open is not None
        held, self._open = self._open, None
        bids = held.bids
        bidders = [n for n in self.views if n in bids and self.in_auction(n)]
        ids = self._pool(bidders)
        if held.best:
            # Bounded bids: the tasks nobody bid on cannot be awarded; the bidders' own stay.
            bid_on = set().union(*(bids[n].keys() for n in bidders))
            mine = set().union(*(self._index.held.get(n, set()) for n in bidders))
            ids &= bid_on | mine
        pool = [self.tasks[t] for t in self._index.ordered(ids)]
        announceable = [r for r in pool if r.status != "executing" or self.settings.preempt]
        if not bidders or not announceable:
            return
        states = [self._agent_state(n, now_s) for n in bidders]
        tstates = [task_state(r.task) for r in pool]
        oracle = BidOracle({n: bids[n] for n in bidders}, self.task_oracle)
        result = run_round(states, tstates, self.policy, oracle, preempt=self.settings.preempt)
        self.rounds += 1
        self.log.append(now_s, "announced", round=self.rounds, tasks=held.new, count=held.count)
        self._log_bids(result, now_s)
        awards = {n: tuple(result.awards.get(n, ())) for n in bidders}
        self._apply(awards, now_s)

    def _kept_assumed_done(self, name: str) -> TaskRecord | None:
        """The task an agent back in contact still flies to, assumed done while it was lost: it
        stays at the head of its awards (comm loss never aborts the current task), and its
        finish report is welcome."""
        view = self.views[name]
        rec = self.tasks.get(view.executing) if view.executing is not None else None
        if rec is not None and rec.status == "assumed_done" and rec.agent == name:
            return rec
        return None

    def _agent_state(self, name: str, now_s: float) -> AgentState:
        view = self.views[name]
        queue = view.queue if view.executing is None else (view.executing, *view.queue)
        # An agent dwelling at its task has only the rest of the dwell left: the queue policies
        # plan with it (counting the whole dwell would make it look late and move work off it).
        busy = None
        rec = self.tasks.get(view.executing) if view.executing is not None else None
        if rec is not None and view.inspecting_since_s is not None:
            busy = max(0.0, rec.task.dwell_s - (now_s - view.inspecting_since_s))
        return dataclasses.replace(
            agent_state(self.specs[name], position_m=view.position_m),
            queue=queue,
            executing=view.executing,
            busy_s=busy,
        )

    def _log_bids(self, result: RoundResult, now_s: float) -> None:
        """The round's bids: a summary (``bids``), and with ``log_bids`` every agent's (``bid``).

        The summary keeps the log, and the report, small at 50 agents x 500 tasks: the number of
        bidders and bids, and each bidder's best bid (task and cost).
        """
        finite = np.isfinite(result.bids)
        best: dict[str, list[object]] = {}
        for i, name in enumerate(result.agents):
            if not finite[i].any():
                continue  # an agent keeping its task under a one-step policy does not bid
            j = int(np.argmin(np.where(finite[i], result.bids[i], np.inf)))
            best[name] = [result.announced[j], round(float(result.bids[i, j]), 2)]
            if self.log_bids:
                bids = {
                    tid: round(float(result.bids[i, k]), 2)
                    for k, tid in enumerate(result.announced)
                    if finite[i, k]
                }
                self.log.append(now_s, "bid", agent=name, round=self.rounds, bids=bids)
        self.log.append(
            now_s,
            "bids",
            round=self.rounds,
            bidders=len(best),
            count=int(finite.sum()),
            best=best,
        )

    def _apply(self, awards: dict[str, tuple[str, ...]], now_s: float) -> None:
        self._version += 1
        given = {tid: (name, k) for name, q in awards.items() for k, tid in enumerate(q)}
        for name, queue in awards.items():
            # Tasks this bidder held (not in execution) that went elsewhere or nowhere: back to
            # the pool unless re-awarded below.
            for tid in list(self._index.held.get(name, ())):
                rec = self.tasks[tid]
                if rec.status == "queued" and tid not in given:
                    rec.status, rec.agent = "open", None
            for k, tid in enumerate(queue):
                rec = self.tasks[tid]
                if rec.closed:
                    continue
                if rec.agent != name or rec.status == "open":
                    self.log.append(now_s, "awarded", agent=name, task=tid, position=k)
                if rec.assigned_s is None:
                    rec.assigned_s = now_s
                if rec.status != "executing" or rec.agent != name:
                    rec.status = "queued"
                rec.agent = name
            infos = tuple(
                TaskInfo.of(self.tasks[t].task) for t in queue if not self.tasks[t].closed
            )
            kept = self._kept_assumed_done(name)
            if kept is not None:
                infos = (TaskInfo.of(kept.task), *infos)
            self.send_award(name, infos)
            view = self.views[name]
            view.queue = tuple(t for t in queue if t != view.executing)
