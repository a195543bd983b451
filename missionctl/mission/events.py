"""The append-only mission event log, and the scripted operator events.

Event types (``Event.type``):

``task_added``, ``task_cancelled``
    The operator added or cancelled a task (cancelled tasks are never awarded again).
``announced``
    A round was held: ``data["round"]`` its number, ``data["tasks"]`` the task ids new to the pool
    since the round before (added, or given back), ``data["count"]`` how many it announced.
``bids``
    A round's bids, summarized: ``data["bidders"]`` and ``data["count"]`` (agents that bid, and
    bids made), and ``data["best"]``, each bidder's lowest bid as ``[task id, cost]``.
``bid``
    With ``--log-bids`` (``log_bids``) only: one agent's bids in a round; ``data["bids"]`` maps
    task id to cost [m] (unreachable omitted).
``awarded``
    A task went to an agent; ``data["position"]`` is its place in the agent's queue.
``unassigned``
    A queued (not started) task was taken back because the agent was lost.
``started``, ``arrived``, ``finished``
    The agent began flying to the task, reached it, and (as the coordinator heard it) finished
    its dwell there; a late report carries ``finished_at_s``.
``preempted``, ``cancelled``, ``finish_ignored``
    The agent dropped a task it was executing on an award; another agent was told to drop a task
    just finished elsewhere; a finish report for a task already closed.
``assumed_done``
    Under ``assume_done``: the coordinator closes the task of a lost agent without reassigning it.
``reassigned``
    Under ``reassign``: the task of a lost agent is announced again after the timeout.
``agent_failed``
    The agent stopped: a scripted failure (``reason: scripted``) or its vehicle's ``fault()``.
``comm_lost``, ``comm_restored``
    Ground truth of the comms model: radio contact going down or up.
``agent_lost``, ``agent_recovered``
    What the coordinator concluded from heartbeats (no heartbeat for ``heartbeat_timeout_s``).
``returned_home``, ``landed``
    The default behaviour brought an agent home and landed it.
``task_edited``, ``agent_command``, ``command``
    The operator moved a task or changed its priority or dwell; commanded an agent
    (``data["command"]``); and the agent acted on the command.
``mission_paused``, ``mission_resumed``, ``mission_aborted``
    The operator paused, resumed or aborted the whole mission.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from typing import Any

from missionctl.spec.model import Task

__all__ = ["AddTask", "CancelTask", "Event", "EventLog", "OperatorEvent"]


@dataclass(frozen=True)
class Event:
    """One entry of the event log."""

    t_s: float
    type: str
    agent: str | None = None
    task: str | None = None
    data: dict[str, Any] = field(default_factory=dict, hash=False)
    seq: int = field(default=0, compare=False)
    """Its place in the log: 1 for the first event, then one more for each (never reused)."""

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"t_s": round(self.t_s, 3), "type": self.type}
        if self.agent is not None:
            out["agent"] = self.agent
        if self.task is not None:
            out["task"] = self.task
        if self.data:
            out["data"] = self.data
        return out


class EventLog:
    """Events in the order they happened; nothing is ever removed or changed.

    Each event gets the next sequence number (``Event.seq``, from 1). :meth:`since` returns the
    events after a number, and :meth:`subscribe` calls a function with every new event as it is
    appended (in the appending thread, so it must be quick: queue the event and return).
    """

    def __init__(self) -> None:
        self._events: list[Event] = []
        self._subscribers: list[Callable[[Event], None]] = []

    def append(
        self,
        t_s: float,
        type: str,
        *,
        agent: str | None = None,
        task: str | None = None,
        **data: Any,
    ) -> Event:
        event = Event(
            t_s=t_s, type=type, agent=agent, task=task, data=data, seq=len(self._events) + 1
        )
        self._events.append(event)
        for notify in tuple(self._subscribers):
            notify(event)
        return event

    def restore(self, events: list[Event]) -> None:
        """Start over from a journal's events, numbered as they were (a resumed mission; the
        only rewrite of the log)."""
        self._events[:] = [replace(e, seq=i + 1) for i, e in enumerate(events)]

    @property
    def last_seq(self) -> int:
        """The sequence number of the latest event (0 before the first)."""
        return len(self._events)

    def since(self, seq: int) -> list[Event]:
        """The events whose sequence number is above ``seq``, in order."""
        return self._events[max(seq, 0) :]

    def subscribe(self, notify: Callable[[Event], None]) -> Callable[[], None]:
        """Call ``notify(event)`` for every later event; returns the function that unsubscribes."""
        self._subscribers.append(notify)

        def unsubscribe() -> None:
            if notify in self._subscribers:
                self._subscribers.remove(notify)

        return unsubscribe

    def __iter__(self) -> Iterator[Event]:
        return iter(self._events)

    def __len__(self) -> int:
        return len(self._events)

    def of_type(self, type: str) -> list[Event]:
        return [e for e in self._events if e.type == type]


@dataclass(frozen=True)
class AddTask:
    """The operator adds ``task`` at ``at_s``."""

    at_s: float
    task: Task


@dataclass(frozen=True)
class CancelTask:
    """The operator cancels task ``task_id`` at ``at_s``."""

    at_s: float
    task_id: str


OperatorEvent = AddTask | CancelTask
