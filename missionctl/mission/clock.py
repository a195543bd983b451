"""Injectable mission clocks: a virtual clock for dry runs and the wall clock for PX4.

The coordinator and the agent only ever ask a :class:`Clock` for the time, so the same code runs a
dry run in seconds of wall time on a :class:`VirtualClock` and a real mission on a
:class:`WallClock`.
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable

from missionctl.errors import MissionError

__all__ = ["Clock", "VirtualClock", "WallClock"]


@runtime_checkable
class Clock(Protocol):
    """Mission time in seconds since the mission started."""

    def now_s(self) -> float:
        """Seconds since the mission started."""
        ...


class VirtualClock:
    """A clock that only moves when told to; the dry run advances it step by step.

    >>> clock = VirtualClock()
    >>> clock.advance(0.5)
    >>> clock.now_s()
    0.5
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self._now_s = float(start_s)

    def now_s(self) -> float:
        return self._now_s

    def advance(self, dt_s: float) -> None:
        """Move the clock forward by ``dt_s`` seconds (must not be negative)."""
        if dt_s < 0:
            raise MissionError(f"virtual clock cannot go back in time (dt_s={dt_s})")
        # Rounding keeps many small steps free of float drift, so reports stay byte-identical.
        self._now_s = round(self._now_s + dt_s, 9)


class WallClock:
    """Monotonic wall time since construction (or since ``start()``)."""

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def start(self) -> None:
        """Restart the count at zero (call when the mission starts)."""
        self._t0 = time.monotonic()

    def now_s(self) -> float:
        return time.monotonic() - self._t0

    def sleep_until(self, t_s: float) -> None:
        """Sleep until mission time ``t_s`` (returns at once if it has passed)."""
        remaining = t_s - self.now_s()
        if remaining > 0:
            time.sleep(remaining)
