"""A wall clock that can run faster than real time, shared by the PX4 dispatcher and emulator.

Every PX4 timer (the 1 s offboard proof of life, the 10 s auto-disarm, the 1 Hz heartbeat) is
expressed in this clock's seconds. Tests give the emulator and the dispatcher the *same*
``time_scale`` so that they agree on time while a 20 s flight takes a few seconds of wall time.
"""

from __future__ import annotations

import threading
import time

__all__ = ["ScaledClock"]


class ScaledClock:
    """Monotonic time since construction, multiplied by ``time_scale``.

    It satisfies the mission's ``Clock`` protocol (``now_s``) and adds sleeping in clock seconds.

    >>> clock = ScaledClock(time_scale=10.0)
    >>> clock.now_s() < 1.0
    True
    """

    def __init__(self, time_scale: float = 1.0) -> None:
        if time_scale <= 0:
            raise ValueError(f"time_scale must be positive, not {time_scale}")
        self.time_scale = float(time_scale)
        self._t0 = time.monotonic()

    def now_s(self) -> float:
        """Clock seconds since construction."""
        return (time.monotonic() - self._t0) * self.time_scale

    def sleep(self, dt_s: float) -> None:
        """Sleep ``dt_s`` clock seconds."""
        if dt_s > 0:
            time.sleep(dt_s / self.time_scale)

    def sleep_until(self, t_s: float) -> None:
        """Sleep until clock time ``t_s`` (returns at once if it has passed)."""
        self.sleep(t_s - self.now_s())

    def wait(self, event: threading.Event, dt_s: float) -> bool:
        """Wait on ``event`` for at most ``dt_s`` clock seconds; True if it was set."""
        return event.wait(max(dt_s, 0.0) / self.time_scale)
