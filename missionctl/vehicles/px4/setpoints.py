"""The offboard setpoint stream: SET_POSITION_TARGET_LOCAL_NED from a dedicated thread.

PX4 drops out of OFFBOARD when setpoints stop for COM_OF_LOSS_T (1 s), so the stream runs on its
own thread at a steady rate and never waits for the mission: not during a dwell, not while a
command waits for its ACK. The target is either a fixed point or a straight line flown at a
given speed (a moving "carrot"), which keeps the vehicle at the agent's speed whatever PX4's own
cruise speed is.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

from missionctl.mavlink import MavComponent, MavFrame, Ned, PositionTargetMask
from missionctl.vehicles.px4.link import Px4Link

__all__ = ["Line", "SetpointStreamer"]


@dataclass(frozen=True)
class Line:
    """Fly from ``start`` to ``goal`` (local NED) at ``speed_mps``, starting at ``t0_s``."""

    start: Ned
    goal: Ned
    speed_mps: float
    t0_s: float

    def at(self, t_s: float) -> Ned:
        length = math.dist(self.start, self.goal)
        if length < 1e-9 or self.speed_mps <= 0:
            return self.goal
        f = min(1.0, max(0.0, (t_s - self.t0_s) * self.speed_mps / length))
        return tuple(a + f * (b - a) for a, b in zip(self.start, self.goal, strict=True))  # type: ignore[return-value]


class SetpointStreamer:
    """Streams the current target to one vehicle at ``rate_hz`` until :meth:`close`."""

    def __init__(self, link: Px4Link, *, rate_hz: float = 20.0) -> None:
        if not 10.0 <= rate_hz <= 50.0:
            raise ValueError(f"setpoint rate must be 10-50 Hz for PX4, not {rate_hz}")
        self.link = link
        self.period_s = 1.0 / rate_hz
        self._lock = threading.Lock()
        self._line: Line | None = None
        self._yaw_ned = 0.0
        self._stop = threading.Event()
        self.started_s: float | None = None
        self.sent = 0
        # An exception on the stream's thread lands in ``link.failure`` (the vehicle's fault).
        self._thread = threading.Thread(
            target=link.guarded(self._run), name=f"px4-setpoints-{link.system_id}", daemon=True
        )

    def hold(self, point_ned: Ned, yaw_ned: float | None = None) -> None:
        """Hold ``point_ned``. Starts the stream on first use."""
        self.fly(point_ned, point_ned, 0.0, yaw_ned)

    def fly(self, start: Ned, goal: Ned, speed_mps: float, yaw_ned: float | None = None) -> None:
        """Move the target along a straight line from ``start`` to ``goal`` at ``speed_mps``."""
        with self._lock:
            self._line = Line(start, goal, speed_mps, self.link.clock.now_s())
            if yaw_ned is not None:
                self._yaw_ned = yaw_ned
        if not self._thread.is_alive() and not self._stop.is_set():
            self.started_s = self.link.clock.now_s()
            self._thread.start()

    def freeze(self) -> Ned | None:
        """Stop the target where it is now and hold it there (the vehicle stops)."""
        point = self.target()
        if point is not None:
            with self._lock:
                self._line = Line(point, point, 0.0, self.link.clock.now_s())
        return point

    def target(self) -> Ned | None:
        with self._lock:
            line = self._line
        return None if line is None else line.at(self.link.clock.now_s())

    def goal(self) -> Ned | None:
        with self._lock:
            return None if self._line is None else self._line.goal

    def streaming_for_s(self) -> float:
        """How long the stream has been running (0 before it starts)."""
        return 0.0 if self.started_s is None else self.link.clock.now_s() - self.started_s

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        clock = self.link.clock
        # A member of an elastic clock: PX4's offboard-loss timer measures this thread's silence.
        with clock.member():
            t0 = clock.now_s()
            while True:
                try:
                    self._send_one(t0)
                except Exception as exc:
                    # Keep streaming: a stream that stops is an offboard loss, a PX4 failsafe.
                    self.link.record_failure(self._thread.name, exc)
                if clock.wait(self._stop, self.period_s):
                    return

    def _send_one(self, t0_s: float) -> None:
        now = self.link.clock.now_s()
        point = self.target()
        if point is None:
            return
        with self._lock:
            yaw = self._yaw_ned
        self.link.send(
            "set_position_target_local_ned",
            int((now - t0_s) * 1000) & 0xFFFFFFFF,
            self.link.system_id,
            MavComponent.AUTOPILOT1,
            MavFrame.LOCAL_NED,
            PositionTargetMask.POSITION_YAW_ONLY,
            point[0], point[1], point[2],
            0.0, 0.0, 0.0,
            0.0, 0.0, 0.0,
            yaw, 0.0,
        )  # fmt: skip
        self.sent += 1
