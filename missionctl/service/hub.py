"""Wake-ups from the mission thread to the server's event loop: new events to stream.

The mission loop runs in its own thread; each SSE subscriber waits in uvicorn's asyncio loop.
:meth:`EventHub.notify` may be called from any thread and wakes every waiter through
``call_soon_threadsafe``; a waiter checks the condition after registering, so a notification
between its last read and its wait is never lost.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import threading
from collections.abc import Callable
from typing import Any

__all__ = ["EventHub", "sse_frame"]


class EventHub:
    """Broadcast "something new" to asyncio waiters in any loop."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._waiters: set[tuple[asyncio.AbstractEventLoop, asyncio.Event]] = set()

    def notify(self) -> None:
        with self._lock:
            waiters = list(self._waiters)
        for loop, event in waiters:
            with contextlib.suppress(RuntimeError):  # a loop that has closed
                loop.call_soon_threadsafe(event.set)

    async def wait(self, ready: Callable[[], bool], timeout_s: float) -> bool:
        """Wait until ``ready()`` holds (checked at each notification), at most ``timeout_s``."""
        key = (asyncio.get_running_loop(), asyncio.Event())
        with self._lock:
            self._waiters.add(key)
        try:
            loop = key[0]
            deadline = loop.time() + timeout_s
            while not ready():
                remaining = deadline - loop.time()
                if remaining <= 0:
                    return False
                key[1].clear()
                if ready():
                    break
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(key[1].wait(), remaining)
            return True
        finally:
            with self._lock:
                self._waiters.discard(key)


def sse_frame(seq: int, payload: dict[str, Any]) -> str:
    """One Server-Sent Event: ``id:`` the sequence number, ``data:`` the event's JSON."""
    return f"id: {seq}\ndata: {json.dumps(payload, separators=(',', ':'))}\n\n"
