"""The PX4-like vehicle: commands, commander rules and failsafes on a point-mass quadrotor.

This is a pure state machine stepped with explicit times (seconds of the emulator's clock), so its
rules can be tested without sockets. :mod:`missionctl.emulator.server` wraps it in a UDP MAVLink
endpoint. Like PX4 it lives in its own local NED frame, origin where it booted, z down; the only
contact with the ENU world is the optional ``obstacle`` callable, which the server builds from the
map and the vehicle's spawn point. The motion (controllers, land detector) is in
:mod:`missionctl.emulator.motion`; which modes can run, and how failsafes fall back, in
:mod:`missionctl.emulator.commander`.

The rules follow PX4 v1.14 with the parameters of :class:`Px4Params` (PX4's names and defaults):
arming needs a local position and a mode that can run and allows arming; auto-disarm after
``COM_DISARM_PRFLT`` without takeoff and ``COM_DISARM_LAND`` after landing; OFFBOARD needs
setpoints younger than ``COM_OF_LOSS_T``; losing them holds for ``COM_FAIL_ACT_T`` (where Hold
can run) and then takes the ``COM_OBL_RC_ACT`` action; a silent GCS for ``COM_DL_LOSS_T`` takes
``NAV_DLL_ACT``. The ``gps-denied`` profile (the default) has a local position only, so Hold,
Return and Mission cannot run and every failsafe lands; the ``gps`` profile has a global one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from missionctl.emulator import commander
from missionctl.emulator.commander import MODE_NAMES, Sensors
from missionctl.emulator.failsafes import Failsafes, PendingFailsafe
from missionctl.emulator.geo import ORIGIN_ALT_M
from missionctl.emulator.motion import Motion
from missionctl.emulator.params import Profile, Px4Params, RcInMode
from missionctl.mavlink import (
    FORCE_DISARM_MAGIC,
    LandedState,
    MavCmd,
    MavFrame,
    MavModeFlag,
    MavResult,
    MavSeverity,
    Ned,
    PositionTargetMask,
    Px4Mode,
)

__all__ = ["Px4Params", "Statustext", "VehicleModel"]

_CRITICAL, _WARNING, _INFO = MavSeverity.CRITICAL, MavSeverity.WARNING, MavSeverity.INFO
_JOYSTICK_MODES = (
    RcInMode.JOYSTICK_ONLY,
    RcInMode.RC_AND_JOYSTICK_FALLBACK,
    RcInMode.RC_OR_JOYSTICK_KEEP_FIRST,
)


def finite_or(value: float, default: float) -> float:
    """MAVLink's NaN (and any non-finite number) in a command parameter means "the default"."""
    return value if math.isfinite(value) else default


def int_param(value: float, default: int = 0) -> int:
    """A command parameter read as an integer, as PX4 casts it; NaN or inf gives ``default``."""
    return int(value) if math.isfinite(value) and abs(value) < 2**31 else default


@dataclass(frozen=True)
class Statustext:
    """A STATUSTEXT the vehicle wants sent: MAV_SEVERITY and at most 50 characters."""

    severity: int
    text: str


@dataclass
class VehicleModel(Failsafes, Motion):
    """One PX4 quadrotor. Call :meth:`step` at the physics rate with the emulator time."""

    system_id: int
    boot_s: float = 0.0
    params: Px4Params = field(default_factory=Px4Params)
    seed: int = 0
    obstacle: Callable[[Ned], bool] | None = None
    """True where the vehicle would hit rock (the server maps NED to the ENU world map)."""
    profile: Profile = "gps-denied"

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.pos: list[float] = [0.0, 0.0, 0.0]
        self.vel: list[float] = [0.0, 0.0, 0.0]
        self.yaw = 0.0
        self.armed = False
        self.armed_at_s = 0.0
        self.took_off = False
        """Climbed out of the takeoff phase (0.5 m) since arming."""
        self.airborne = False
        """PX4's ``_have_taken_off_since_arming``: the land detector left "landed" since arming."""
        self.landed_state = LandedState.ON_GROUND
        self.landed_at_s: float | None = None
        self.mode = Px4Mode.AUTO_LOITER
        self.home: tuple[float, float, float, float] | None = None
        """Local NED home and heading. PX4 keeps one without GPS too, but says so only with."""
        self.setpoint_pos: Ned | None = None
        self.setpoint_vel: Ned | None = None
        self.setpoint_yaw: float | None = None
        self.last_setpoint_s = -math.inf
        self.last_manual_control_s = -math.inf
        self.last_gcs_heartbeat_s: float | None = None
        self.data_link_lost = False
        self.hold_pos: Ned = (0.0, 0.0, 0.0)
        self.takeoff_z: float | None = None
        self.failsafe: PendingFailsafe | None = None
        self.rtl_phase = "climb"
        self.collided = False
        self.consumed_mah = 0.0
        self.outbox: list[Statustext] = []
        self.wants_home_sent = False
        self.now_s = self.boot_s

    # -- sensed state ---------------------------------------------------------------------------
    def lpos_valid(self, now_s: float) -> bool:
        return now_s - self.boot_s >= self.params.ekf_init_s

    def gpos_valid(self, now_s: float) -> bool:
        return self.profile == "gps" and self.lpos_valid(now_s)

    def home_valid(self) -> bool:
        """What PX4 reports: a home with a global position (never in the gps-denied profile)."""
        return self.home is not None and self.profile == "gps"

    def manual_control_ok(self, now_s: float) -> bool:
        """A joystick (MANUAL_CONTROL) heard within COM_RC_LOSS_T, where COM_RC_IN_MODE allows."""
        p = self.params
        fresh = now_s - self.last_manual_control_s < p.com_rc_loss_t_s
        return p.com_rc_in_mode in _JOYSTICK_MODES and fresh

    def sensors(self, now_s: float) -> Sensors:
        return Sensors(
            local_position=self.lpos_valid(now_s),
            global_position=self.gpos_valid(now_s),
            home=self.home is not None,
            manual_control=self.manual_control_ok(now_s),
            offboard_signal=self.offboard_signal_ok(now_s),
        )

    def can_arm(self, now_s: float) -> bool:
        """PX4's pre-arm check for the current mode (SYS_STATUS's PREARM_CHECK health bit)."""
        return self._arming_refusal(now_s) is None

    def time_boot_ms(self, now_s: float) -> int:
        return int(max(now_s - self.boot_s, 0.0) * 1000) & 0xFFFFFFFF

    def reported_position(self) -> tuple[float, ...]:
        """Position and velocity as LOCAL_POSITION_NED reports them, with sensor noise."""
        noise = self.rng.normal(0.0, self.params.noise_m, 6)
        return tuple(float(v) for v in (*np.add(self.pos, noise[:3]), *np.add(self.vel, noise[3:])))

    def offboard_signal_ok(self, now_s: float) -> bool:
        """PX4's proof of life: a valid setpoint younger than COM_OF_LOSS_T."""
        return now_s - self.last_setpoint_s < self.params.com_of_loss_t_s

    def battery_remaining(self) -> float:
        """The battery's charge left, 0..1."""
        capacity = self.params.bat_capacity_mah
        return 1.0 if capacity <= 0 else max(0.0, 1.0 - self.consumed_mah / capacity)

    # -- inputs ---------------------------------------------------------------------------------
    def targets_me(self, target_system: int, target_component: int) -> bool:
        """A COMMAND must name this system exactly (0 is not accepted) and the autopilot or all."""
        return target_system == self.system_id and target_component in (0, 1)

    def handle_command(self, command: int, params: tuple[float, ...], now_s: float) -> int:
        """Apply a COMMAND_LONG or COMMAND_INT addressed to this vehicle; return the MAV_RESULT.

        NaN (MAVLink's "unused") in a parameter means its default, as in PX4.
        """
        p1, p2, p3 = params[0], params[1], params[2]
        self._auto_home(now_s)
        if command == MavCmd.COMPONENT_ARM_DISARM:
            if finite_or(p1, 0.0) >= 0.5:
                return self._arm(now_s)
            return self._disarm(now_s, forced=int_param(p2) == FORCE_DISARM_MAGIC)
        if command == MavCmd.DO_SET_MODE:
            return self._set_mode(int_param(p1), int_param(p2), int_param(p3), now_s)
        if command == MavCmd.NAV_TAKEOFF:
            return self._takeoff(finite_or(params[6], math.nan), now_s)
        if command == MavCmd.NAV_LAND:
            return self._switch(Px4Mode.AUTO_LAND, now_s)
        if command == MavCmd.NAV_RETURN_TO_LAUNCH:
            return self._switch(Px4Mode.AUTO_RTL, now_s)
        if command == MavCmd.NAV_LOITER_UNLIM:
            return self._switch(Px4Mode.AUTO_LOITER, now_s)
        if command == MavCmd.MISSION_START:
            return self._switch(Px4Mode.AUTO_MISSION, now_s)
        if command == MavCmd.DO_SET_HOME:
            if finite_or(p1, 0.0) < 0.5 and self.profile != "gps":
                return MavResult.DENIED  # a home at a global position needs one
            if not self.lpos_valid(now_s):
                return self._reject("Set home denied: No valid local position estimate")
            self._set_home()
            return MavResult.ACCEPTED
        return MavResult.UNSUPPORTED

    def handle_setpoint(
        self,
        *,
        target_system: int,
        frame: int,
        type_mask: int,
        position: Ned,
        velocity: Ned,
        yaw: float,
        now_s: float,
    ) -> bool:
        """Apply SET_POSITION_TARGET_LOCAL_NED; True if it counted as a valid setpoint.

        Unlike a COMMAND, a setpoint to target system 0 is obeyed, as PX4's receiver does. One
        with a NaN or infinite value where it asks to be followed is not a setpoint at all: it
        neither moves the vehicle nor keeps OFFBOARD alive.
        """
        if target_system not in (0, self.system_id):
            return False
        if frame not in (MavFrame.LOCAL_NED, MavFrame.BODY_NED):
            return False
        use_pos = not type_mask & PositionTargetMask.POSITION
        use_vel = not type_mask & PositionTargetMask.VELOCITY
        use_yaw = not type_mask & PositionTargetMask.YAW_IGNORE
        if not (use_pos or use_vel):
            return False
        used = [*(position if use_pos else ()), *(velocity if use_vel else ())]
        if not all(math.isfinite(v) for v in used) or (use_yaw and not math.isfinite(yaw)):
            return False
        if frame == MavFrame.BODY_NED:
            # Body frame: rotated by the current heading; positions are offsets from here.
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            position = (
                self.pos[0] + c * position[0] - s * position[1],
                self.pos[1] + s * position[0] + c * position[1],
                self.pos[2] + position[2],
            )
            velocity = (
                c * velocity[0] - s * velocity[1],
                s * velocity[0] + c * velocity[1],
                velocity[2],
            )
        self.setpoint_pos = position if use_pos else None
        self.setpoint_vel = velocity if (use_vel and not use_pos) else None
        self.setpoint_yaw = yaw if use_yaw else None
        self.last_setpoint_s = now_s
        return True

    def handle_manual_control(self, target_system: int, now_s: float) -> None:
        """A MANUAL_CONTROL (joystick) message: manual control while it keeps coming."""
        if target_system == self.system_id:
            self.last_manual_control_s = now_s

    def handle_gcs_heartbeat(self, now_s: float) -> None:
        self.last_gcs_heartbeat_s = now_s
        if self.data_link_lost:
            self.data_link_lost = False
            self.say(_INFO, "Data link regained")

    def inject_mode(self, mode: Px4Mode, reason: str = "") -> None:
        """A mode change nobody asked for (an RC switch, a failsafe of another cause)."""
        self._enter(mode)
        if reason:
            self.say(_WARNING, reason)

    def say(self, severity: int, text: str) -> None:
        self.outbox.append(Statustext(severity, text[:50]))

    def base_mode(self) -> int:
        return MavModeFlag.CUSTOM_MODE_ENABLED | (MavModeFlag.SAFETY_ARMED if self.armed else 0)

    # -- commander ------------------------------------------------------------------------------
    def _reject(self, text: str, why: str | None = None) -> int:
        self.say(_CRITICAL, text)
        if why:
            self.say(_CRITICAL, why)
        return MavResult.TEMPORARILY_REJECTED

    def _arming_refusal(self, now_s: float) -> str | None:
        s = self.sensors(now_s)
        if not s.local_position:
            return "No valid local position estimate"
        return commander.arming_refusal(self.mode, s)

    def _arm(self, now_s: float) -> int:
        if self.armed:
            return MavResult.ACCEPTED
        if (why := self._arming_refusal(now_s)) is not None:
            return self._reject(f"Arming denied: {why}")
        self.armed, self.armed_at_s, self.took_off, self.airborne = True, now_s, False, False
        self.landed_at_s = None
        if self.landed_state == LandedState.ON_GROUND:
            self._set_home()  # PX4 sets home where it arms
        self.hold_pos = tuple(self.pos)  # type: ignore[assignment]
        if self.mode is Px4Mode.AUTO_TAKEOFF:
            self._start_takeoff(math.nan)
        self.say(_INFO, "Armed by external command")
        return MavResult.ACCEPTED

    def _set_home(self) -> None:
        self.home = (*self.pos, self.yaw)  # type: ignore[assignment]
        self.wants_home_sent = True

    def _disarm(self, now_s: float, *, forced: bool) -> int:
        if not self.armed:
            return MavResult.ACCEPTED
        if self.landed_state != LandedState.ON_GROUND and not forced:
            return self._reject("Disarming denied: not landed")
        self._do_disarm("Disarmed by external command")
        return MavResult.ACCEPTED

    def _do_disarm(self, text: str) -> None:
        self.armed = False
        self.vel = [0.0, 0.0, 0.0]
        self.failsafe = None
        self.takeoff_z = None
        self.say(_INFO, text)

    def _set_mode(self, base_mode: int, main: int, sub: int, now_s: float) -> int:
        if not base_mode & MavModeFlag.CUSTOM_MODE_ENABLED:
            return MavResult.ACCEPTED
        # PX4 casts the floats to uint8: a packed mode word (6 << 16) becomes main mode 0, which
        # matches no mode, and the command is ACCEPTED with nothing changed.
        wanted = Px4Mode.from_pair(main & 0xFF, sub & 0xFF)
        if wanted is None:
            return MavResult.ACCEPTED
        if wanted is Px4Mode.AUTO_TAKEOFF:
            return self._takeoff(math.nan, now_s)
        return self._switch(wanted, now_s)

    def _switch(self, wanted: Px4Mode, now_s: float) -> int:
        """Switch to ``wanted`` if it can run now (PX4's "currently not available" otherwise)."""
        why = commander.missing_for(wanted, self.sensors(now_s))
        if why is not None:
            if wanted is Px4Mode.OFFBOARD:
                return self._reject("Switching to Offboard is currently not available")
            return self._reject(
                f"Switching to {MODE_NAMES[wanted]} is currently not available", why
            )
        if wanted is not self.mode:
            self._enter(wanted)
        self.failsafe = None
        return MavResult.ACCEPTED

    def _takeoff(self, amsl_m: float, now_s: float) -> int:
        """NAV_TAKEOFF, or a switch to TAKEOFF mode: climb to MIS_TAKEOFF_ALT once armed."""
        result = self._switch(Px4Mode.AUTO_TAKEOFF, now_s)
        if result == MavResult.ACCEPTED and self.armed:
            self._start_takeoff(amsl_m)
        return result

    def _start_takeoff(self, amsl_m: float) -> None:
        base = self.home[2] if self.home is not None else self.pos[2]
        height = self.params.mis_takeoff_alt_m
        if math.isfinite(amsl_m) and self.profile == "gps":
            height = amsl_m - self.home_amsl_m()
        self.takeoff_z = min(self.pos[2], base - max(height, 0.0))
        self.hold_pos = (self.pos[0], self.pos[1], self.takeoff_z)

    def home_amsl_m(self) -> float:
        """Home's altitude above mean sea level (the gps profile's origin is at ORIGIN_ALT_M)."""
        return ORIGIN_ALT_M - (self.home[2] if self.home is not None else 0.0)

    def _enter(self, mode: Px4Mode) -> None:
        self.mode = mode
        self.hold_pos = tuple(self.pos)  # type: ignore[assignment]
        self.rtl_phase = "climb"
        if mode is not Px4Mode.AUTO_TAKEOFF:
            self.takeoff_z = None
