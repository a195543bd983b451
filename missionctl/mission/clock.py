"""Mission clocks behind one protocol: ``now_s()`` and ``sleep_until(t_s)``, in mission seconds.

The mission loop only asks a :class:`Clock` for the time and sleeps until its next step, so the
same loop runs a dry run in seconds of wall time on a :class:`VirtualClock`, a paced dry run on
a :class:`PacedClock`, a real mission on a :class:`WallClock` and a PX4 rehearsal on the
emulator's ``ScaledClock``. :class:`MissionClock` counts mission time from the moment the fleet
is ready (:meth:`MissionClock.start`), whatever the clock underneath says then. Wall seconds
appear only inside a clock.
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable

from missionctl.errors import MissionError

__all__ = ["Clock", "MissionClock", "PacedClock", "VirtualClock", "WallClock"]


@runtime_checkable
class Clock(Protocol):
    """Time in seconds; sleeping until a time."""

    def now_s(self) -> float:
        """Seconds since the clock's zero."""
        ...

    def sleep_until(self, t_s: float) -> None:
        """Return once the clock reads ``t_s`` (at once if it has passed)."""
        ...


class VirtualClock:
    """A clock that moves only when slept on: a dry run jumps from step to step.

    >>> clock = VirtualClock()
    >>> clock.sleep_until(0.5)
    >>> clock.now_s()
    0.5
    """

    def __init__(self, start_s: float = 0.0) -> None:
        self._now_s = float(start_s)

    def now_s(self) -> float:
        return self._now_s

    def sleep_until(self, t_s: float) -> None:
        # Rounding keeps many small steps free of float drift, so reports stay byte-identical.
        self._now_s = max(self._now_s, round(t_s, 9))

    def advance(self, dt_s: float) -> None:
        """Move the clock forward by ``dt_s`` seconds (must not be negative)."""
        if dt_s < 0:
            raise MissionError(f"virtual clock cannot go back in time (dt_s={dt_s})")
        self.sleep_until(self._now_s + dt_s)


class PacedClock(VirtualClock):
    """A virtual clock paced to the wall: ``time_scale`` mission seconds per wall second.

    The mission still steps exactly as on a :class:`VirtualClock` (the same report); sleeping
    also waits for the wall clock to catch up, so ``--realtime`` (1) and ``serve --time-scale``
    show the mission as it unfolds.

    Wall time the mission did not step through (waiting for ``serve --start paused`` to be
    started, a process stalled) is not made up by racing: at most ``max_lag_s`` of wall time
    behind is, and the pace goes on from there. Otherwise a mission started after ten seconds
    at ``--time-scale 20`` would run its first 200 s as fast as the machine can.
    """

    def __init__(self, time_scale: float = 1.0, *, max_lag_s: float = 0.25) -> None:
        super().__init__()
        if time_scale <= 0:
            raise MissionError(f"time_scale must be positive, not {time_scale}")
        self.time_scale = float(time_scale)
        self.max_lag_s = max_lag_s
        self._wall0 = time.monotonic()

    def sleep_until(self, t_s: float) -> None:
        super().sleep_until(t_s)
        behind = (time.monotonic() - self._wall0) - self.now_s() / self.time_scale
        if behind > self.max_lag_s:
            self._wall0 += behind - self.max_lag_s
        elif behind < 0:
            time.sleep(-behind)


class WallClock:
    """Monotonic wall time since construction, times ``time_scale``.

    Unlike a :class:`PacedClock`, it never waits for the loop: a loop that falls behind finds
    the time moved on, as agents on other machines, whose clocks follow this one, find it.
    """

    def __init__(self, time_scale: float = 1.0) -> None:
        if time_scale <= 0:
            raise MissionError(f"time_scale must be positive, not {time_scale}")
        self.time_scale = float(time_scale)
        self._t0 = time.monotonic()

    def now_s(self) -> float:
        return (time.monotonic() - self._t0) * self.time_scale

    def sleep_until(self, t_s: float) -> None:
        remaining = (t_s - self.now_s()) / self.time_scale
        if remaining > 0:
            time.sleep(remaining)


class MissionClock:
    """Mission time: ``base`` time since :meth:`start`, so that t = 0 is when the fleet is ready.

    A PX4 rehearsal's clock starts before the emulators and the links come up; counting from it
    would put the first step, and every scripted event due before it, seconds late.
    """

    def __init__(self, base: Clock) -> None:
        self.base = base
        self._t0: float | None = None

    @property
    def started(self) -> bool:
        return self._t0 is not None

    def start(self, at_s: float = 0.0) -> None:
        """Mission time ``at_s`` (0, or a resumed mission's) is now (once; later calls change
        nothing)."""
        if self._t0 is None:
            self._t0 = self.base.now_s() - at_s

    def now_s(self) -> float:
        if self._t0 is None:
            return 0.0
        return self.base.now_s() - self._t0

    def sleep_until(self, t_s: float) -> None:
        self.base.sleep_until(t_s + (self._t0 or 0.0))
