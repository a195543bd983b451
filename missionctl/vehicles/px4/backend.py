"""``Px4Vehicle``: the :class:`VehicleBackend` of one PX4 flown in OFFBOARD over MAVLink.

Every command is non-blocking: the first call sends, later calls read what the link heard. The
rules it keeps are PX4's (see docs/px4.md): stream setpoints for 1 s before OFFBOARD; the mode is
what the heartbeat says, never what an ACK says; TEMPORARILY_REJECTED is a refusal; take off
soon after arming; arrival is "close and slow for N samples"; landing is done when disarmed on
the ground. If PX4 leaves OFFBOARD unasked, :meth:`fault` says why and the vehicle is never
switched back blindly.
"""

from __future__ import annotations

import math
import threading

from missionctl.errors import DispatchError
from missionctl.mavlink import (
    LandedState,
    LocalFrame,
    MavCmd,
    MavModeFlag,
    Ned,
    Px4Mode,
    ScaledClock,
    mode_name,
)
from missionctl.mission.vehicle import VehicleBackend
from missionctl.outcome import Outcome
from missionctl.spec.model import Vec3
from missionctl.vehicles.px4.commands import CommandChannel, CommandState
from missionctl.vehicles.px4.link import Px4Link
from missionctl.vehicles.px4.ops import Op, OpBook, Px4Tuning
from missionctl.vehicles.px4.params import ParamReader
from missionctl.vehicles.px4.setpoints import SetpointStreamer

__all__ = ["Px4Tuning", "Px4Vehicle"]

_ARMED_BIT = MavModeFlag.SAFETY_ARMED
_OFFBOARD_WORD = Px4Mode.OFFBOARD.word


#: How close to a point an agent on PX4 counts as at it [m] (``arrival_tolerance_m``).
AT_POINT_TOLERANCE_M = 0.25


class Px4Vehicle(OpBook, VehicleBackend):
    """One PX4 quadrotor. ``origin_enu_m`` is where its local NED frame starts in the ENU map."""

    def __init__(
        self,
        name: str,
        *,
        url: str,
        system_id: int,
        origin_enu_m: Vec3,
        clock: ScaledClock,
        speed_mps: float = 1.0,
        vertical_speed_mps: float = 1.0,
        signing_key: bytes | None = None,
        tuning: Px4Tuning | None = None,
    ) -> None:
        self.name = name
        self.system_id = system_id
        self.clock = clock
        self.frame = LocalFrame(origin_enu_m)
        self.speed_mps = speed_mps
        self.vertical_speed_mps = vertical_speed_mps
        self.tuning = tuning or Px4Tuning()
        self.link = Px4Link(url, system_id=system_id, clock=clock, signing_key=signing_key)
        self.commands = CommandChannel(
            self.link, ack_timeout_s=self.tuning.ack_timeout_s, retries=self.tuning.retries
        )
        self.streamer = SetpointStreamer(self.link, rate_hz=self.tuning.setpoint_rate_hz)
        self._lock = threading.RLock()
        self._ops: dict[str, Op] = {}
        self._fault: str | None = None
        # "off": not ours; "requested": DO_SET_MODE OFFBOARD sent; "held": the heartbeat said
        # OFFBOARD since. A behaviour tree stops calling set_offboard as soon as "In OFFBOARD
        # mode" holds, so the monitor, not the command, must notice that it was reached.
        self._offboard = "off"
        self._flying_on_purpose = False
        self._home_enu: Vec3 | None = None
        self._arrival_ned: Ned | None = None
        self._settled = 0
        self._odometry_last: Ned | None = None
        self.distance_m = 0.0
        """Distance flown [m] (the mission report reads it)."""
        self.params = ParamReader(self.link)
        """The PX4 parameters read so far (:data:`~missionctl.vehicles.px4.params.WATCHED`)."""
        self.link.add_listener(self._on_message)
        self.link.add_service(self._monitor)

    # -- connection -----------------------------------------------------------------------------
    def ready(self) -> str | None:
        """None when ready to fly, else what is still missing."""
        st, now = self.link.state, self.clock.now_s()
        with self.link.lock:
            if self.link.failure is not None:
                return f"dispatcher error: {self.link.failure}"
            if st.heartbeat_s is None:
                others = sorted(st.other_systems)
                heard = f" (heard PX4 system ids {others})" if others else ""
                return f"no HEARTBEAT from a PX4 with system id {self.system_id}{heard}"
            if st.position is None or now - st.position.received_s > 1.0:
                return "LOCAL_POSITION_NED is not flowing (no local position estimate)"
            # Not HOME_POSITION: a GPS-denied PX4 never sends one (its home has no global
            # position). Home is where the vehicle stands when it arms.
            if st.landed_state != LandedState.ON_GROUND:
                return "EXTENDED_SYS_STATE does not say on ground"
        return None

    def wait_ready(self, timeout_s: float = 30.0) -> None:
        """Block until :meth:`ready`; raise :class:`DispatchError` naming what is missing."""
        deadline = self.clock.now_s() + timeout_s
        while (missing := self.ready()) is not None:
            if self.clock.now_s() > deadline:
                raise DispatchError(
                    f"{self.name} (system {self.system_id} on {self.link.url}): not ready after "
                    f"{timeout_s:g} s: {missing}"
                )
            self.clock.sleep(0.05)

    def close(self) -> None:
        """Stop the setpoint stream and the link."""
        self.streamer.close()
        self.link.close()

    # -- sensed state ---------------------------------------------------------------------------
    def _ned(self) -> Ned | None:
        with self.link.lock:
            pos = self.link.state.position
        return None if pos is None else pos.position_ned_m

    def position_m(self) -> Vec3:
        ned = self._ned()
        return self.frame.origin_enu_m if ned is None else self.frame.to_enu(ned)

    def home_m(self) -> Vec3 | None:
        return self._home_enu

    def is_armed(self) -> bool:
        with self.link.lock:
            return bool(self.link.state.base_mode & _ARMED_BIT)

    def in_offboard(self) -> bool:
        with self.link.lock:
            st = self.link.state
            return st.heartbeat_s is not None and st.custom_mode == _OFFBOARD_WORD

    def is_flying(self) -> bool:
        with self.link.lock:
            return self.link.state.landed_state == LandedState.IN_AIR

    def is_landed(self) -> bool:
        with self.link.lock:
            return self.link.state.landed_state == LandedState.ON_GROUND

    @property
    def arrival_tolerance_m(self) -> float:
        # The agent's "at a point" is looser than the goto's own arrival check, so that a goto
        # that succeeded is always "at" its target.
        return AT_POINT_TOLERANCE_M

    def odometer_m(self) -> float:
        return self.distance_m

    def battery_fraction(self) -> float | None:
        """The charge PX4 reports (BATTERY_STATUS, else SYS_STATUS), or None before it has."""
        with self.link.lock:
            return self.link.state.battery_fraction

    def fault(self) -> str | None:
        # Check now, not only on the monitor thread's next turn, so a caller that just saw the
        # mode change also sees the reason.
        try:
            self._monitor(self.clock.now_s())
        except Exception as exc:  # a bug here must fail this vehicle, not the mission loop
            self.link.record_failure("fault check", exc)
            self._set_fault(f"dispatcher error: {self.link.failure}")
        with self._lock:
            return self._fault

    # -- commands -------------------------------------------------------------------------------
    def set_home(self) -> Outcome:
        """Home is the local position here (and again where the vehicle arms, as PX4 does).

        No DO_SET_HOME and no HOME_POSITION: a GPS-denied PX4 reports no home, and the
        mission's home is a point in this vehicle's local frame anyway.
        """
        op = self._op("set_home", None)
        if op.outcome is not Outcome.RUNNING:
            return op.outcome
        ned = self._ned() if self.ready() is None else None
        if ned is None:
            return self._time_out(op, "a local position", self.tuning.confirm_timeout_s * 3)
        with self._lock:
            self._home_enu = self.frame.to_enu(ned)
        return self._finish(op, Outcome.SUCCESS)

    def arm(self) -> Outcome:
        if self.fault() is not None:
            return Outcome.FAILURE
        op = self._op("arm", None)
        if self.is_armed():
            self.commands.forget(MavCmd.COMPONENT_ARM_DISARM)
            ned = self._ned()
            if ned is not None and self.is_landed():
                with self._lock:
                    self._home_enu = self.frame.to_enu(ned)  # home: where it armed
            return self._finish(op, Outcome.SUCCESS, keep=False)
        if op.cmd is None and not self.in_offboard():
            # PX4 arms only in a mode that can run: not Hold (its mode after boot) without
            # GPS, not Position or Manual without RC. OFFBOARD, holding where it stands, can.
            before = self.set_offboard()
            if before is Outcome.FAILURE:
                note = f"OFFBOARD before arming: {self.last_note('set_offboard')}"
                return self._finish(op, Outcome.FAILURE, note=note)
            return Outcome.RUNNING
        if op.cmd is None:
            ned = self._ned()
            if ned is not None and self.is_landed():
                # After an auto-disarm the stream may still point at an old climb, which an
                # armed PX4 in OFFBOARD would fly to at once.
                self.streamer.hold(ned)
            op.cmd = self.commands.send(MavCmd.COMPONENT_ARM_DISARM, 1.0)
        if (failed := self._settle(op, "ARM")) is not None:
            return failed
        if op.cmd.state is CommandState.ACCEPTED:
            return self._time_out(op, "armed bit in the HEARTBEAT", self._confirm_s(op))
        return Outcome.RUNNING

    def set_offboard(self) -> Outcome:
        if self.fault() is not None:
            return Outcome.FAILURE  # never switch back blindly after PX4 took over
        op = self._op("set_offboard", None)
        if self.in_offboard():
            with self._lock:
                self._offboard = "held"
            self.commands.forget(MavCmd.DO_SET_MODE)
            return self._finish(op, Outcome.SUCCESS, keep=False)
        if op.cmd is None:
            if not self.is_flying():
                ned = self._ned()
                if ned is not None and self.streamer.goal() != ned and "held" not in op.extra:
                    op.extra["held"] = 1.0
                    self.streamer.hold(ned)  # an OFFBOARD switch on the ground must not move
            if self.streamer.streaming_for_s() < self.tuning.stream_before_offboard_s:
                return self._time_out(op, "a setpoint stream to start", 10.0)
            # param1: custom mode enabled; param2: PX4 main mode; param3: sub mode. Never the
            # packed heartbeat word: PX4 ACKs that as ACCEPTED and does nothing.
            with self._lock:
                if self._offboard == "off":
                    self._offboard = "requested"
            op.cmd = self.commands.send(
                MavCmd.DO_SET_MODE,
                MavModeFlag.CUSTOM_MODE_ENABLED,
                Px4Mode.OFFBOARD.main,
                Px4Mode.OFFBOARD.sub,
            )
        if (failed := self._settle(op, "DO_SET_MODE OFFBOARD")) is not None:
            with self._lock:
                if self._offboard == "requested":
                    self._offboard = "off"
            return failed
        if op.cmd.state is CommandState.ACCEPTED:
            # ACCEPTED is not the mode: only the heartbeat's custom_mode is.
            return self._time_out(op, "OFFBOARD in the HEARTBEAT", self._confirm_s(op))
        return Outcome.RUNNING

    def takeoff(self, height_m: float) -> Outcome:
        if self.fault() is not None:
            return Outcome.FAILURE
        op = self._op("takeoff", height_m)
        if op.outcome is not Outcome.RUNNING:
            return op.outcome
        if not (self.is_armed() and self.in_offboard()):
            return self._finish(op, Outcome.FAILURE, note="takeoff needs armed and OFFBOARD")
        if "goal_d" not in op.extra:
            ned = self._ned()
            if ned is None:
                return Outcome.RUNNING
            goal = (ned[0], ned[1], ned[2] - height_m)
            op.extra["goal_d"] = goal[2]
            with self._lock:
                self._flying_on_purpose = True
            self._fly_to(ned, goal, self.vertical_speed_mps)
        if self._arrived() and self.is_flying():
            return self._finish(op, Outcome.SUCCESS)
        return Outcome.RUNNING

    def goto(self, target_m: Vec3) -> Outcome:
        if self.fault() is not None:
            return Outcome.FAILURE
        goal = self.frame.to_ned(target_m)
        op = self._op("goto", goal)
        if op.outcome is not Outcome.RUNNING:
            return op.outcome
        if "started" not in op.extra:
            op.extra["started"] = 1.0
            start = self.streamer.target() or self._ned() or goal
            self._fly_to(start, goal, self._line_speed(start, goal))
        if not (self.is_armed() and self.in_offboard()):
            return self._finish(op, Outcome.FAILURE, note="not armed in OFFBOARD")
        if self._arrived():
            return self._finish(op, Outcome.SUCCESS)
        return Outcome.RUNNING

    def hold(self) -> None:
        with self._lock:
            op = self._ops.get("goto")
            if op is not None and op.outcome is Outcome.RUNNING:
                del self._ops["goto"]
        point = self.streamer.freeze()
        if point is not None:
            self._set_arrival(point)

    def land(self) -> Outcome:
        op = self._op("land", None)
        if op.outcome is not Outcome.RUNNING:
            return op.outcome
        if op.cmd is None:
            if self.is_landed() and not self.is_armed():
                return self._finish(op, Outcome.SUCCESS, keep=False)
            if self.in_offboard() and self.is_flying():
                # Stop first: PX4 lands where NAV_LAND finds it, and a vehicle still closing on
                # its hover point would touch down short of it (at home means at home).
                if "settle_s" not in op.extra:
                    op.extra["settle_s"] = self.clock.now_s()
                    point = self.streamer.freeze()
                    if point is not None:
                        self._set_arrival(point)
                waited = self.clock.now_s() - op.extra["settle_s"]
                if not self._arrived() and waited < self.tuning.settle_before_land_s:
                    return Outcome.RUNNING
            with self._lock:
                # Leaving OFFBOARD is asked for now, so it is not a fault.
                self._offboard = "off"
            self.streamer.freeze()
            nan = math.nan  # NaN: land here, keep the heading
            op.cmd = self.commands.send(MavCmd.NAV_LAND, 0.0, 0.0, 0.0, nan, nan, nan, nan)
        if op.cmd.state in (CommandState.REFUSED, CommandState.NO_ACK):
            with self._lock:
                self._offboard = "held" if self.in_offboard() else "off"
        if (failed := self._settle(op, "NAV_LAND")) is not None:
            return failed
        if op.cmd.state is CommandState.ACCEPTED:
            if self.is_landed() and not self.is_armed():
                ned = self._ned()
                if ned is not None:
                    self.streamer.hold(ned)
                with self._lock:
                    self._flying_on_purpose = False
                    # A later flight starts afresh: its takeoff and gotos are new commands.
                    for kind in ("takeoff", "goto", "arm", "set_offboard"):
                        self._ops.pop(kind, None)
                return self._finish(op, Outcome.SUCCESS, keep=False)
            return self._time_out(op, "disarmed on the ground", self.tuning.land_timeout_s)
        return Outcome.RUNNING

    # -- helpers --------------------------------------------------------------------------------
    def _line_speed(self, start: Ned, goal: Ned) -> float:
        horizontal = math.dist(start[:2], goal[:2])
        vertical = abs(goal[2] - start[2])
        if vertical < 1e-6:
            return self.speed_mps
        # The line speed that keeps both the horizontal and the vertical limit.
        t = max(horizontal / self.speed_mps, vertical / self.vertical_speed_mps)
        return math.dist(start, goal) / t if t > 0 else self.speed_mps

    def _fly_to(self, start: Ned, goal: Ned, speed_mps: float) -> None:
        self._set_arrival(goal)
        self.streamer.fly(start, goal, speed_mps)

    def _set_arrival(self, goal: Ned) -> None:
        with self._lock:
            self._arrival_ned, self._settled = goal, 0

    def _arrived(self) -> bool:
        with self._lock:
            return self._settled >= self.tuning.arrival_samples

    # -- link callbacks (reader and housekeeping threads) ----------------------------------------
    def _on_message(self, msg: object, now_s: float) -> None:
        kind = msg.get_type()  # type: ignore[attr-defined]
        if kind == "LOCAL_POSITION_NED":
            if self.streamer.started_s is None:
                # Stream from the first position on, holding where it is: by the time OFFBOARD
                # is wanted the proof of life is long established.
                self.streamer.hold((msg.x, msg.y, msg.z))  # type: ignore[attr-defined]
            self._odometry((msg.x, msg.y, msg.z))  # type: ignore[attr-defined]
            with self._lock:
                goal = self._arrival_ned
                if goal is None:
                    return
                p = (msg.x, msg.y, msg.z)  # type: ignore[attr-defined]
                v = (msg.vx, msg.vy, msg.vz)  # type: ignore[attr-defined]
                close = math.dist(p, goal) <= self.tuning.arrival_tolerance_m
                slow = math.hypot(*v) <= self.tuning.arrival_speed_mps
                self._settled = self._settled + 1 if close and slow else 0
        elif kind == "STATUSTEXT":
            text = str(getattr(msg, "text", ""))
            if "collision" in text.lower():
                self._set_fault(f"PX4 reports a collision: {text!r}")

    def _odometry(self, p: Ned) -> None:
        last = self._odometry_last
        if last is None:
            self._odometry_last = p
            return
        step = math.dist(p, last)
        if step >= self.tuning.odometry_step_m:
            self.distance_m += step
            self._odometry_last = p

    def _set_fault(self, reason: str) -> None:
        with self._lock:
            if self._fault is None:
                self._fault = f"{self.name} (system {self.system_id}): {reason}"
                self._offboard = "off"
        # Keep streaming, but stand still: if PX4 hands control back, the vehicle holds.
        self.streamer.freeze()

    def _monitor(self, now_s: float) -> None:
        if self.link.failure is not None:
            # One of our threads hit a bug: what this vehicle does is no longer known.
            self._set_fault(f"dispatcher error: {self.link.failure}")
            return
        st = self.link.state
        with self.link.lock:
            hb, word, base = st.heartbeat_s, st.custom_mode, st.base_mode
            rebooted, landed = st.rebooted, st.landed_state
        with self._lock:
            if self._offboard == "requested" and hb is not None and word == _OFFBOARD_WORD:
                self._offboard = "held"
            held, flying = self._offboard == "held", self._flying_on_purpose
        if hb is not None and now_s - hb > self.tuning.link_timeout_s:
            self._set_fault(f"link lost: no HEARTBEAT for {now_s - hb:.1f} s")
        elif rebooted:
            self._set_fault("the autopilot rebooted")
        elif held and hb is not None and word != _OFFBOARD_WORD:
            self._set_fault(
                f"PX4 left OFFBOARD unasked (now {mode_name(word)}: failsafe or RC override); "
                "not switching back"
            )
        elif flying and not base & _ARMED_BIT and landed != LandedState.ON_GROUND:
            self._set_fault("PX4 disarmed in the air")
