"""The coordinator: the task pool, auction rounds, heartbeats, lost agents and reallocation.

Round timing
    A round is held every ``1 / auction.rate_hz`` seconds of mission time (on a fixed cadence
    from t = 0) and, in addition, immediately when a task is added, finished, cancelled or given
    back to the pool. A round with nothing to announce, or no agent to bid, is not held and not
    counted.

Who bids
    Only agents that are not lost and whose link is up at that instant: the announce reaches
    them and their bids come back. Their bids are their own (see :mod:`missionctl.mission.bidding`).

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
        After ``auction.reallocation_timeout_s`` more seconds without the agent, the task is
        announced again (``reassigned``) and another agent finishes it. If the first agent comes
        back and finishes it first, the other is told to drop it, so it is still finished once.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from missionctl.allocation.round import RoundResult, run_round
from missionctl.allocation.state import AgentState, agent_state, task_state
from missionctl.mission.agent import MissionAgent
from missionctl.mission.comms import Comms
from missionctl.mission.events import EventLog
from missionctl.spec.model import AuctionSettings, Task

__all__ = ["Coordinator", "TaskRecord"]

_CLOSED = frozenset({"finished", "cancelled", "assumed_done"})


@dataclass
class TaskRecord:
    """The coordinator's view of one task (mutable: it is the live pool)."""

    task: Task
    added_s: float
    status: str = "open"  # open | queued | executing | finished | cancelled | assumed_done
    agent: str | None = None
    assigned_s: float | None = None
    finished_s: float | None = None
    reassign_at_s: float | None = None

    @property
    def closed(self) -> bool:
        return self.status in _CLOSED


@dataclass
class _AgentView:
    last_heard_s: float
    executing: str | None = None
    queue: tuple[str, ...] = ()
    lost: bool = False


class Coordinator:
    """Auctioneer and bookkeeper of one mission.

    Parameters
    ----------
    settings:
        The mission's auction settings (rate, reallocation policy, timeouts, preempt).
    agents:
        The fleet, by name; messages to them go through ``link_up``.
    policy, oracle:
        The allocation policy and the cost oracle whose agent lengths are the agents' own bids.
    comms:
        Counts the bytes of every announce, bid and award message.
    link_up:
        Whether an agent's radio link is up now (ground truth of the comms model).
    log:
        The mission's event log.
    """

    def __init__(
        self,
        settings: AuctionSettings,
        agents: Mapping[str, MissionAgent],
        *,
        policy: Any,
        oracle: Any,
        comms: Comms,
        link_up: Callable[[str], bool],
        log: EventLog,
    ) -> None:
        self.settings = settings
        self.agents = agents
        self.policy = policy
        self.oracle = oracle
        self.comms = comms
        self.link_up = link_up
        self.log = log
        self.tasks: dict[str, TaskRecord] = {}
        self.rounds = 0
        self._views = {name: _AgentView(last_heard_s=0.0) for name in agents}
        self._period_s = 1.0 / settings.rate_hz if settings.rate_hz > 0 else math.inf
        self._next_round_s = 0.0
        self._round_due = False

    # -- operator -----------------------------------------------------------------------------
    def add_task(self, task: Task, now_s: float) -> None:
        self.tasks[task.id] = TaskRecord(task=task, added_s=now_s)
        self.log.append(now_s, "task_added", task=task.id, location_m=list(task.location_m))
        self._round_due = True

    def cancel_task(self, task_id: str, now_s: float) -> None:
        rec = self.tasks[task_id]
        if rec.closed:
            return
        holder = rec.agent if rec.status in ("queued", "executing") else None
        rec.status = "cancelled"
        self.log.append(now_s, "task_cancelled", task=task_id, agent=holder)
        if holder is not None:
            self._send_cancel(holder, task_id)
        self._round_due = True

    @property
    def all_closed(self) -> bool:
        return all(r.closed for r in self.tasks.values())

    # -- one step ---------------------------------------------------------------------------
    def step(self, now_s: float) -> None:
        """Read messages, detect lost agents, reallocate, and hold a round if one is due."""
        for name, agent in self.agents.items():
            if self.link_up(name):
                self._hear(name, agent, now_s)
        self._detect_lost(now_s)
        for rec in self.tasks.values():
            if rec.reassign_at_s is not None and now_s >= rec.reassign_at_s and not rec.closed:
                self.log.append(now_s, "reassigned", task=rec.task.id, agent=rec.agent)
                self._reopen(rec)
        periodic = now_s + 1e-9 >= self._next_round_s
        if periodic:
            while self._next_round_s <= now_s + 1e-9:
                self._next_round_s += self._period_s
        if periodic or self._round_due:
            self._round_due = False
            self._round(now_s)

    def _hear(self, name: str, agent: MissionAgent, now_s: float) -> None:
        view = self._views[name]
        for msg in agent.outbox:
            if msg["type"] == "started":
                rec = self.tasks.get(msg["task"])
                if rec is not None and not rec.closed:
                    rec.status, rec.agent, rec.reassign_at_s = "executing", name, None
            elif msg["type"] == "finished":
                self._finished(name, msg["task"], float(msg["t_s"]), now_s)
        agent.outbox.clear()
        hb = agent.heartbeat()
        view.last_heard_s = now_s
        if view.lost:
            view.lost = False
            self.log.append(now_s, "agent_recovered", agent=name)
            self._round_due = True
        view.executing, view.queue = hb["executing"], tuple(hb["queue"])
        held = {hb["executing"], *hb["queue"]}
        for rec in self.tasks.values():
            if rec.agent != name:
                continue
            if rec.status in ("queued", "executing") and rec.task.id not in held:
                # The agent dropped it (it finished its task out of contact and let its queue go).
                self.log.append(now_s, "unassigned", task=rec.task.id, agent=name, reason="dropped")
                self._reopen(rec)
            elif rec.task.id == hb["executing"] and rec.status == "open":
                rec.status, rec.reassign_at_s = "executing", None

    def _finished(self, name: str, task_id: str, at_s: float, now_s: float) -> None:
        rec = self.tasks.get(task_id)
        if rec is None:
            return
        if rec.status in ("finished", "cancelled"):
            self.log.append(now_s, "finish_ignored", agent=name, task=task_id, status=rec.status)
            return
        other = rec.agent if rec.agent != name and rec.status in ("queued", "executing") else None
        rec.status, rec.agent, rec.finished_s, rec.reassign_at_s = "finished", name, at_s, None
        data: dict[str, Any] = {} if at_s == now_s else {"finished_at_s": round(at_s, 3)}
        self.log.append(now_s, "finished", agent=name, task=task_id, **data)
        if other is not None:
            self._send_cancel(other, task_id)
            self.log.append(now_s, "cancelled", agent=other, task=task_id, reason="finished")
        self._round_due = True

    def _detect_lost(self, now_s: float) -> None:
        timeout = self.settings.heartbeat_timeout_s
        for name, view in self._views.items():
            if view.lost or now_s - view.last_heard_s <= timeout:
                continue
            view.lost = True
            self.log.append(now_s, "agent_lost", agent=name, last_heard_s=view.last_heard_s)
            for rec in self.tasks.values():
                if rec.agent != name or rec.closed:
                    continue
                if rec.status == "queued":
                    self.log.append(
                        now_s, "unassigned", task=rec.task.id, agent=name, reason="lost"
                    )
                    self._reopen(rec)
                elif rec.status == "executing":
                    if self.settings.reallocation == "assume_done":
                        rec.status = "assumed_done"
                        self.log.append(now_s, "assumed_done", task=rec.task.id, agent=name)
                    else:
                        rec.reassign_at_s = now_s + self.settings.reallocation_timeout_s

    def _reopen(self, rec: TaskRecord) -> None:
        rec.status, rec.reassign_at_s = "open", None
        self._round_due = True

    # -- messages ---------------------------------------------------------------------------
    def _send_cancel(self, name: str, task_id: str) -> None:
        if self.link_up(name):
            self.agents[name].receive_cancel(task_id)

    # -- auction ----------------------------------------------------------------------------
    def _round(self, now_s: float) -> None:
        bidders = [n for n in self.agents if not self._views[n].lost and self.link_up(n)]
        pool = [
            r
            for r in self.tasks.values()
            if r.status == "open" or (r.status in ("queued", "executing") and r.agent in bidders)
        ]
        announceable = [r for r in pool if r.status != "executing" or self.settings.preempt]
        if not bidders or not announceable:
            return
        states = [self._agent_state(n) for n in bidders]
        tstates = [task_state(r.task) for r in pool]
        result = run_round(states, tstates, self.policy, self.oracle, preempt=self.settings.preempt)
        self.rounds += 1
        announced = list(result.announced)
        self.log.append(now_s, "announced", round=self.rounds, tasks=announced)
        self.comms.send(
            {
                "type": "announce",
                "round": self.rounds,
                "tasks": [_task_msg(self.tasks[t].task) for t in announced],
            }
        )
        self._bids(result, now_s)
        awards = {n: tuple(result.awards.get(n, ())) for n in bidders}
        self.comms.send({"type": "award", "round": self.rounds, "awards": awards})
        self._apply(awards, now_s)

    def _agent_state(self, name: str) -> AgentState:
        agent, view = self.agents[name], self._views[name]
        queue = view.queue if view.executing is None else (view.executing, *view.queue)
        return dataclasses.replace(
            agent_state(agent.spec, position_m=agent.position_m()),
            queue=queue,
            executing=view.executing,
        )

    def _bids(self, result: RoundResult, now_s: float) -> None:
        for i, name in enumerate(result.agents):
            bids = {
                tid: round(float(result.bids[i, j]), 2)
                for j, tid in enumerate(result.announced)
                if math.isfinite(float(result.bids[i, j]))
            }
            if not bids:
                continue  # an agent keeping its task under a one-step policy does not bid
            self.log.append(now_s, "bid", agent=name, round=self.rounds, bids=bids)
            self.comms.send({"type": "bid", "round": self.rounds, "agent": name, "bids": bids})

    def _apply(self, awards: dict[str, tuple[str, ...]], now_s: float) -> None:
        given = {tid: (name, k) for name, q in awards.items() for k, tid in enumerate(q)}
        for name, queue in awards.items():
            # Tasks this bidder held (not in execution) that went elsewhere or nowhere: back to
            # the pool unless re-awarded below.
            for rec in self.tasks.values():
                if rec.agent == name and rec.status == "queued" and rec.task.id not in given:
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
            self.agents[name].receive_award(
                tuple(self.tasks[t].task for t in queue if not self.tasks[t].closed)
            )
            view = self._views[name]
            view.queue = tuple(t for t in queue if t != view.executing)


def _task_msg(task: Task) -> dict[str, Any]:
    msg: dict[str, Any] = {
        "id": task.id,
        "xyz": [round(c, 2) for c in task.location_m],
        "type": task.type,
        "dwell_s": task.dwell_s,
    }
    if task.requires:
        msg["requires"] = task.requires
    return msg
