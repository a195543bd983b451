"""Group commit: one thread writes the journal, in the order batches were taken.

The mission loop hands over a batch after each step and goes on at once; an operator command
hands over its batch and waits for its :class:`Ticket`, which is set once the batch, and every
batch before it, is committed. Batches that queue up while a commit is on disk are merged into
the next transaction, so the journal costs one sync per commit, not per step or command.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable

from missionctl.errors import JournalError
from missionctl.service.journal import Journal, JournalBatch

__all__ = ["JournalWriter", "Ticket", "merge"]


class Ticket:
    """Set once a batch is on disk; ``error`` says why it never will be."""

    def __init__(self) -> None:
        self._done = threading.Event()
        self.error: JournalError | None = None

    def set(self, error: JournalError | None = None) -> None:
        self.error = error
        self._done.set()

    def wait(self, timeout_s: float | None = None) -> None:
        """Return once durable; raise the write's :class:`JournalError` if it failed."""
        if not self._done.wait(timeout_s):
            raise JournalError("the journal did not commit in time")
        if self.error is not None:
            raise self.error


def merge(batches: list[JournalBatch]) -> JournalBatch:
    """One batch with the effect of writing ``batches`` in order (later rows win)."""
    out = JournalBatch()
    tasks: dict[str, dict[str, object]] = {}
    for b in batches:
        out.commands += b.commands
        out.events += b.events
        for row in b.tasks:
            tasks[str(row["id"])] = row  # dict order: first insertion keeps the task's place
        out.agents.update(b.agents)
        if b.progress is not None:
            out.progress = b.progress
        out.meta.update(b.meta)
    out.tasks = list(tasks.values())
    return out


class JournalWriter:
    """The journal's writing thread; without a journal, every ticket is durable at once.

    ``on_durable(seq)`` is called with the highest event sequence number on disk after each
    commit.
    """

    def __init__(self, journal: Journal | None, on_durable: Callable[[int], None]) -> None:
        self.journal = journal
        self._on_durable = on_durable
        self._queue: queue.Queue[tuple[JournalBatch, int, Ticket] | None] = queue.Queue()
        self.error: JournalError | None = None
        self.commits = 0
        self._thread: threading.Thread | None = None
        if journal is not None:
            self._thread = threading.Thread(target=self._run, name="journal", daemon=True)
            self._thread.start()

    def submit(self, batch: JournalBatch, last_seq: int) -> Ticket:
        """Queue ``batch`` (whose events end at ``last_seq``) for the next commit."""
        ticket = Ticket()
        if self._thread is None:
            self._on_durable(last_seq)
            ticket.set()
        elif self.error is not None:
            ticket.set(self.error)
        else:
            self._queue.put((batch, last_seq, ticket))
        return ticket

    def close(self) -> None:
        """Write what is queued, stop the thread and close the journal (checkpointed)."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        if self.journal is not None:
            self.journal.close()
            self.journal = None

    def _run(self) -> None:
        assert self.journal is not None
        stop = False
        while not stop:
            item = self._queue.get()
            if item is None:
                break
            items = [item]
            while True:
                try:
                    more = self._queue.get_nowait()
                except queue.Empty:
                    break
                if more is None:
                    stop = True
                    break
                items.append(more)
            try:
                if self.error is not None:
                    raise self.error
                self.journal.write(merge([b for b, _, _ in items]))
                self.commits += 1
            except JournalError as exc:
                self.error = exc
                for _, _, ticket in items:
                    ticket.set(exc)
                continue
            self._on_durable(max(seq for _, seq, _ in items))
            for _, _, ticket in items:
                ticket.set()
