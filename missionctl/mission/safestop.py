"""The safe stop of a running mission, the same for ``run`` (dry run, ``--realtime``, PX4) and
``serve``.

On the first SIGINT or SIGTERM (or a fatal error), the auction stops for good and every agent
this process flies comes down by the mission's ``stop.action``: ``return_home`` (fly home and
land), ``land`` (where it is) or ``hold_then_land`` (hover ``stop.hold_s``, then land). The loop
keeps stepping, so PX4 vehicles keep their setpoint stream and really land and disarm, until
every agent is down and disarmed or ``stop.settle_timeout_s`` of wall time has passed. A
second signal lands every agent where it is at once and ends the loop without waiting. A fatal
error lands them where they are (the planner that failed is not trusted to bring them home).
Either way the caller then writes the report, marked ``interrupted``.

The signal handlers only count signals; the loop reads the count between steps (it never waits
longer than one step), so no lock is ever taken inside a handler.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from collections.abc import Iterator
from types import FrameType
from typing import TYPE_CHECKING

from missionctl.errors import MissionError
from missionctl.spec.model import StopSettings

if TYPE_CHECKING:
    from missionctl.mission.session import MissionRun

__all__ = ["SafeStop", "StopControl"]


class StopControl:
    """Stop requests: from signals (inside :meth:`signals`) or from code (:meth:`request`)."""

    def __init__(self) -> None:
        self.count = 0
        self.reason: str | None = None

    def request(self, reason: str) -> None:
        self.count += 1
        if self.reason is None:
            self.reason = reason

    @contextlib.contextmanager
    def signals(self) -> Iterator[StopControl]:
        """Count SIGINT and SIGTERM while inside (main thread only; elsewhere a no-op)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return

        def handler(signum: int, frame: FrameType | None) -> None:
            self.request(signal.Signals(signum).name)

        previous = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for s, h in previous.items():
                signal.signal(s, h)


class SafeStop:
    """Applies stop requests to a :class:`MissionRun` between its steps (see the module's doc)."""

    def __init__(self, control: StopControl, policy: StopSettings) -> None:
        self.control = control
        self.policy = policy
        self.error: MissionError | None = None
        self._since: float | None = None

    @property
    def stopping(self) -> bool:
        return self._since is not None

    def check(self, run: MissionRun) -> bool:
        """Before a step: begin or escalate the stop the signals ask for. True when the loop
        must end now (a second signal, or the settle bound has passed)."""
        control = self.control
        if control.count >= 2:
            run.stop("land", reason=run.stop_reason or control.reason or "signal")
            return True
        if control.count == 1 and run.stop_action is None:
            self.begin(run, self.policy.action, control.reason or "signal")
        if run.stop_action is not None and self._since is None:
            self._since = time.monotonic()  # stopped by someone else (the operator's abort)
        return self._since is not None and (
            time.monotonic() - self._since >= self.policy.settle_timeout_s
        )

    def begin(self, run: MissionRun, action: str, reason: str) -> None:
        self._since = time.monotonic()
        run.stop(action, reason=reason, hold_s=self.policy.hold_s)

    def failed(self, run: MissionRun, exc: MissionError) -> None:
        """A step raised: land everyone where they are, or give up if stopping failed too."""
        if self.error is not None or run.stop_action == "land":
            raise exc
        self.error = exc
        self.begin(run, "land", f"error: {exc}")
