"""The coordinator's indexes over its task pool, kept as task records change.

A mission of 3 agents and 10,000 tasks takes some 10,000 rounds and 150,000 steps: whatever the
coordinator does over every task in a step or a round makes it quadratic. So the pool keeps, as
its records change (:class:`~missionctl.mission.views.TaskRecord` reports every change of its
task, status, agent and reassignment time), the open tasks, each agent's tasks not closed, the
tasks waiting to be reassigned, the tasks edited since the last announce, and the order in which
the tasks were added (rounds and the event log follow it, as they followed the pool's order).
"""

from __future__ import annotations

from collections.abc import Iterable

from missionctl.mission.views import CLOSED, TaskRecord

__all__ = ["PoolIndex"]

#: Where a record sits: open, its holder (not closed), not closed, waiting to be reassigned.
_Place = tuple[bool, str | None, bool, bool]


class PoolIndex:
    """Sets of task ids by what the coordinator asks of its pool (see the module docstring)."""

    def __init__(self) -> None:
        self.open: set[str] = set()
        self.held: dict[str, set[str]] = {}
        self.live: set[str] = set()
        self.reassigning: set[str] = set()
        self.edited: set[str] = set()
        self.order: dict[str, int] = {}
        self._place: dict[str, _Place] = {}

    def attach(self, rec: TaskRecord) -> None:
        """Index a record, and have it report its changes here."""
        self.order.setdefault(rec.task.id, len(self.order))
        object.__setattr__(rec, "_index", self)
        self.moved(rec)

    def rebuild(self, records: Iterable[TaskRecord]) -> None:
        """Index these records afresh (the pool was replaced: a resumed mission)."""
        self.__init__()  # type: ignore[misc]
        for rec in records:
            self.attach(rec)

    def changed(self, rec: TaskRecord, name: str) -> None:
        """A watched attribute of ``rec`` was set (called by the record)."""
        if name == "task":
            self.edited.add(rec.task.id)
        self.moved(rec)

    def moved(self, rec: TaskRecord) -> None:
        tid = rec.task.id
        closed = rec.status in CLOSED
        new: _Place = (
            rec.status == "open",
            None if closed else rec.agent,
            not closed,
            rec.reassign_at_s is not None and not closed,
        )
        old = self._place.get(tid)
        if old == new:
            return
        self._place[tid] = new
        if old is not None:
            self._toggle(tid, old, False)
        self._toggle(tid, new, True)

    def _toggle(self, tid: str, place: _Place, on: bool) -> None:
        is_open, holder, live, waiting = place
        for flag, target in ((is_open, self.open), (live, self.live), (waiting, self.reassigning)):
            if flag:
                (target.add if on else target.discard)(tid)
        if holder is not None:
            held = self.held.setdefault(holder, set())
            (held.add if on else held.discard)(tid)

    def ordered(self, ids: Iterable[str]) -> list[str]:
        """``ids`` in the order their tasks were added."""
        order = self.order
        return sorted(ids, key=order.__getitem__)
