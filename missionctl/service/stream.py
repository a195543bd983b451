"""The event stream of ``GET /api/events/stream``: Server-Sent Events, and live state frames.

Each event goes out as ``id: SEQ`` and ``data: EVENT``, so a browser's ``EventSource`` resumes
after ``Last-Event-ID`` by itself. A live stream (``?live=true``, the operator console's) also
carries ``event: state`` frames without an ``id`` (they do not move ``Last-Event-ID``), at most
one per :data:`STATE_PERIOD_S`: the mission, every agent, and the tasks changed since the last
frame, so that a page follows the fleet from the one stream.
"""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Any

from fastapi import Request
from pydantic import TypeAdapter
from starlette.concurrency import run_in_threadpool

from missionctl.service.hub import sse_frame
from missionctl.service.live import LiveMission
from missionctl.service.models import EventView, TaskView

__all__ = ["STATE_PERIOD_S", "StateFrames", "event_dicts", "event_stream"]

#: The shortest time between two ``state`` frames of a live stream [s of wall].
STATE_PERIOD_S = 0.2
_TASKS = TypeAdapter(list[TaskView])


def event_dicts(events: list[EventView]) -> list[dict[str, Any]]:
    """Events as the API answers them: ``seq`` first-class, empty fields left out."""
    return [e.model_dump(exclude_none=True, exclude_defaults=True) | {"seq": e.seq} for e in events]


async def event_stream(
    live: LiveMission, request: Request, start: int, state: StateFrames | None
) -> AsyncIterator[str]:
    """Every event after ``start``, then each new one as it is journaled; with ``state``,
    its frames too. Ends when the client goes away or the server closes."""
    seq = start
    yield "retry: 2000\n\n"
    loop = asyncio.get_running_loop()
    quiet_since = loop.time()
    while not request.app.state.closing:
        events = live.events_since(seq, 1000)
        for event in event_dicts(events):
            yield sse_frame(event["seq"], event)
            seq = event["seq"]
        if state is not None and loop.time() >= state.next_at:
            # In a worker thread: the views take the mission's lock, which a step may hold.
            frame = await run_in_threadpool(state.frame)
            state.next_at = loop.time() + STATE_PERIOD_S
            if frame is not None:
                yield frame
                quiet_since = loop.time()
        if events:
            quiet_since = loop.time()
            continue
        if await request.is_disconnected():
            return

        def ready(after: int = seq) -> bool:
            return live.last_seq() > after or bool(request.app.state.closing)

        wait_s = 15.0 if state is None else max(0.0, state.next_at - loop.time())
        if not await live.hub.wait(ready, wait_s) and loop.time() - quiet_since >= 15.0:
            yield ": keep-alive\n\n"
            quiet_since = loop.time()


class StateFrames:
    """The ``event: state`` frames of one live stream: only what changed since its last one."""

    def __init__(self, live: LiveMission) -> None:
        self.live = live
        self.next_at = 0.0
        self.rev = 0
        self._last: tuple[bytes, bytes] | None = None  # None: no frame sent yet

    def frame(self) -> str | None:
        """The next frame, or None when nothing changed."""
        mission = self.live.mission_view().model_dump_json().encode()
        agents = self.live.agents_json()
        reset = self._last is None
        rev, tasks = self.live.tasks_since(self.rev)
        if not tasks and not reset and self._last == (mission, agents):
            return None
        self.rev, self._last = rev, (mission, agents)
        body = b"".join(
            (
                b'{"mission":',
                mission,
                b',"agents":',
                agents,
                b',"tasks":',
                _TASKS.dump_json(tasks),
                f',"task_rev":{rev},"reset":{"true" if reset else "false"}}}'.encode(),
            )
        )
        return f"event: state\ndata: {body.decode()}\n\n"
