"""The MAVLink side's clock: wall time that can run faster, shared by the dispatcher and emulator.

Every PX4 timer (the 1 s offboard proof of life, the 10 s auto-disarm, the 1 Hz heartbeat) is
expressed in this clock's seconds. Tests give the emulator and the dispatcher the *same*
``time_scale`` so that they agree on time while a 20 s flight takes a few seconds of wall time.

A rehearsal with the emulator in the same process can make the clock *elastic*
(``max_step_s``): when the whole process was stalled (a loaded machine deschedules it, all its
threads at once), the clock pauses for the stall instead of jumping over it. Compressed time
multiplies every stall: at ``time_scale=10`` a 150 ms hiccup is 1.5 s of PX4 time, an offboard
loss for an emulator that gets the CPU before the setpoint thread does. Paused, the emulated
PX4 and the dispatcher both see the same short step, as they would on a machine that keeps up.

A stall can also hit one thread only: the process is busy (one core's worth of Python at most,
under the GIL) and the setpoint thread or an emulator waits its turn while others read the
clock. So the threads whose silence a timer measures, the emulator loops, the setpoint streams
and the readers, join the clock as *members* (:meth:`member`), and an elastic clock never runs
more than ``max_step_s`` ahead of the member that read it least recently. A member that has not
read it for ``_MEMBER_STALE_S`` of wall time is blocked or gone, not starved, and no longer holds
it back, so the clock never stops for good.

A real PX4 keeps its own time, so a clock for one is never elastic.
"""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Callable, Iterator

__all__ = ["REHEARSAL_MAX_STEP_S", "ScaledClock"]

#: ``max_step_s`` of a rehearsal's clock: a quarter of PX4's shortest timer (the 1 s offboard
#: loss), and more than ten of the emulator's 20 ms physics steps, which read the clock each.
REHEARSAL_MAX_STEP_S = 0.25
#: Wall seconds after which a silent member stops holding the clock back. Every member loops at
#: least every 50 ms of wall time; one silent for 2 s is stuck, not waiting for the CPU.
_MEMBER_STALE_S = 2.0


class ScaledClock:
    """Monotonic time since construction, multiplied by ``time_scale``.

    It satisfies the mission's ``Clock`` protocol (``now_s``) and adds sleeping in clock seconds.
    With ``max_step_s``, no two successive readings (by any thread) are further apart than that:
    the excess of a longer gap, a stall of the process, is time the clock stands still.
    ``wall_s`` is the source of wall time (monotonic seconds).

    >>> clock = ScaledClock(time_scale=10.0)
    >>> clock.now_s() < 1.0
    True
    """

    def __init__(
        self,
        time_scale: float = 1.0,
        *,
        max_step_s: float | None = None,
        wall_s: Callable[[], float] = time.monotonic,
    ) -> None:
        if time_scale <= 0:
            raise ValueError(f"time_scale must be positive, not {time_scale}")
        if max_step_s is not None and max_step_s <= 0:
            raise ValueError(f"max_step_s must be positive, not {max_step_s}")
        self.time_scale = float(time_scale)
        self.max_step_s = max_step_s
        self._wall_s = wall_s
        self._t0 = wall_s()
        self._lock = threading.Lock()
        self._last_wall = self._t0
        self._now = 0.0
        self._members: dict[int, tuple[float, float]] = {}  # thread id -> (clock s, wall s)
        self.paused_s = 0.0
        """Clock seconds the elastic clock stood still for stalls so far (0 if not elastic)."""

    def now_s(self) -> float:
        """Clock seconds since construction (less the stalls, when elastic)."""
        if self.max_step_s is None:
            return (self._wall_s() - self._t0) * self.time_scale
        with self._lock:
            wall = self._wall_s()
            step = (wall - self._last_wall) * self.time_scale
            self._last_wall = wall
            allowed = min(step, self.max_step_s)
            me = threading.get_ident()
            for ident, (seen_s, seen_wall) in self._members.items():
                if ident != me and wall - seen_wall < _MEMBER_STALE_S:
                    allowed = min(allowed, seen_s + self.max_step_s - self._now)
            allowed = max(allowed, 0.0)
            self.paused_s += step - allowed
            self._now += allowed
            if me in self._members:
                self._members[me] = (self._now, wall)
            return self._now

    @contextlib.contextmanager
    def member(self) -> Iterator[None]:
        """While inside, the calling thread holds an elastic clock back (see the module doc).

        A thread joins for the loop of its body: ``with clock.member(): while ...: ...``.
        No effect on a clock that is not elastic.
        """
        if self.max_step_s is None:
            yield
            return
        me = threading.get_ident()
        with self._lock:
            self._members[me] = (self._now, self._wall_s())
        try:
            yield
        finally:
            with self._lock:
                self._members.pop(me, None)

    def sleep(self, dt_s: float) -> None:
        """Sleep ``dt_s`` clock seconds (of the wall clock's pace; a pause ends it no later)."""
        if dt_s > 0:
            time.sleep(dt_s / self.time_scale)

    def sleep_until(self, t_s: float) -> None:
        """Sleep until clock time ``t_s`` (returns at once if it has passed)."""
        while (remaining := t_s - self.now_s()) > 0:
            self.sleep(remaining)

    def wait(self, event: threading.Event, dt_s: float) -> bool:
        """Wait on ``event`` for at most ``dt_s`` clock seconds; True if it was set."""
        return event.wait(max(dt_s, 0.0) / self.time_scale)
