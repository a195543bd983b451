"""The PX4-like vehicle: commander rules, offboard failsafe, land detector and point-mass motion.

This is a pure state machine stepped with explicit times (seconds of the emulator's clock), so its
rules can be tested without sockets. :mod:`missionctl.emulator.server` wraps it in a UDP MAVLink
endpoint. Like PX4 it lives in its own local NED frame, origin where it booted, z down; the only
contact with the ENU world is the optional ``obstacle`` callable, which the server builds from the
map and the vehicle's spawn point.

The rules follow PX4 v1.14 defaults (parameter names in :class:`Px4Params`):
arming needs a local position; auto-disarm after ``COM_DISARM_PRFLT`` without takeoff and
``COM_DISARM_LAND`` after landing; OFFBOARD needs setpoints younger than ``COM_OF_LOSS_T``; losing
them holds for ``COM_FAIL_ACT_T`` and then takes the ``COM_OBL_RC_ACT`` action.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from missionctl.mavlink import (
    FORCE_DISARM_MAGIC,
    LandedState,
    MavCmd,
    MavFrame,
    MavResult,
    MavSeverity,
    MsgId,
    Ned,
    PositionTargetMask,
    Px4Mode,
)

__all__ = ["Px4Params", "Statustext", "VehicleModel"]

_CRITICAL, _WARNING, _INFO = MavSeverity.CRITICAL, MavSeverity.WARNING, MavSeverity.INFO


@dataclass(frozen=True)
class Px4Params:
    """The PX4 parameters the emulator honours (seconds, metres, m/s), with PX4's defaults."""

    com_of_loss_t_s: float = 1.0
    """COM_OF_LOSS_T: offboard setpoints older than this are lost."""
    com_fail_act_t_s: float = 5.0
    """COM_FAIL_ACT_T: hold this long before the failsafe action."""
    com_obl_rc_act: Literal["position", "return", "land", "hold"] = "position"
    """COM_OBL_RC_ACT: action on offboard loss. Position mode without RC falls back to return."""
    com_disarm_prflt_s: float = 10.0
    """COM_DISARM_PRFLT: disarm when no takeoff follows arming within this time."""
    com_disarm_land_s: float = 2.0
    """COM_DISARM_LAND: disarm this long after landing."""
    ekf_init_s: float = 2.0
    """Time after boot until the estimator gives a local position."""
    xy_vel_max_mps: float = 5.0
    """MPC_XY_CRUISE: horizontal speed limit."""
    z_vel_max_up_mps: float = 3.0
    """MPC_Z_VEL_MAX_UP."""
    z_vel_max_dn_mps: float = 1.5
    """MPC_Z_VEL_MAX_DN."""
    acc_max_mps2: float = 3.0
    """MPC_ACC_HOR: acceleration limit (used on all axes)."""
    land_speed_mps: float = 0.7
    """MPC_LAND_SPEED."""
    pos_gain: float = 1.0
    """MPC_XY_P / MPC_Z_P: position error to velocity [1/s]."""
    yaw_rate_max_rps: float = math.radians(90.0)
    noise_m: float = 0.01
    """Standard deviation of the reported position [m] (centimetre noise)."""
    dt_s: float = 0.02
    """Physics step."""


@dataclass(frozen=True)
class Statustext:
    """A STATUSTEXT the vehicle wants sent: MAV_SEVERITY and at most 50 characters."""

    severity: int
    text: str


@dataclass
class _Failsafe:
    lost_at_s: float
    action_at_s: float


@dataclass
class VehicleModel:
    """One PX4 quadrotor. Call :meth:`step` at the physics rate with the emulator time."""

    system_id: int
    boot_s: float = 0.0
    params: Px4Params = field(default_factory=Px4Params)
    seed: int = 0
    obstacle: Callable[[Ned], bool] | None = None
    """True where the vehicle would hit rock (the server maps NED to the ENU world map)."""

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
        self.setpoint_pos: Ned | None = None
        self.setpoint_vel: Ned | None = None
        self.setpoint_yaw: float | None = None
        self.last_setpoint_s = -math.inf
        self.hold_pos: Ned = (0.0, 0.0, 0.0)
        self.failsafe: _Failsafe | None = None
        self.rtl_phase: Literal["return", "land"] = "return"
        self.collided = False
        self.outbox: list[Statustext] = []
        self.wants_home_sent = False
        self.now_s = self.boot_s

    # -- sensed state ---------------------------------------------------------------------------
    def lpos_valid(self, now_s: float) -> bool:
        return now_s - self.boot_s >= self.params.ekf_init_s

    def time_boot_ms(self, now_s: float) -> int:
        return int(max(now_s - self.boot_s, 0.0) * 1000) & 0xFFFFFFFF

    def reported_position(self) -> tuple[float, ...]:
        """Position and velocity as LOCAL_POSITION_NED reports them, with sensor noise."""
        noise = self.rng.normal(0.0, self.params.noise_m, 6)
        return tuple(float(v) for v in (*np.add(self.pos, noise[:3]), *np.add(self.vel, noise[3:])))

    def offboard_signal_ok(self, now_s: float) -> bool:
        """PX4's proof of life: a valid setpoint younger than COM_OF_LOSS_T."""
        return now_s - self.last_setpoint_s < self.params.com_of_loss_t_s

    # -- inputs ---------------------------------------------------------------------------------
    def targets_me(self, target_system: int, target_component: int) -> bool:
        """A COMMAND must name this system exactly (0 is not accepted) and the autopilot or all."""
        return target_system == self.system_id and target_component in (0, 1)

    def handle_command(self, command: int, params: tuple[float, ...], now_s: float) -> int:
        """Apply a COMMAND_LONG addressed to this vehicle; return the MavResult to ACK."""
        p1, p2, p3 = params[0], params[1], params[2]
        if command == MavCmd.COMPONENT_ARM_DISARM:
            if p1 >= 0.5:
                return self._arm(now_s)
            return self._disarm(now_s, forced=int(p2) == FORCE_DISARM_MAGIC)
        if command == MavCmd.DO_SET_MODE:
            return self._set_mode(int(p1), p2, p3, now_s)
        if command == MavCmd.NAV_LAND:
            if not self.lpos_valid(now_s):
                return self._reject("Land denied: no local position")
            self._enter(Px4Mode.AUTO_LAND)
            return MavResult.ACCEPTED
        if command == MavCmd.NAV_RETURN_TO_LAUNCH:
            if self.home is None:
                return self._reject("Return denied: no home position")
            self._enter(Px4Mode.AUTO_RTL)
            return MavResult.ACCEPTED
        if command == MavCmd.DO_SET_HOME:
            if p1 < 0.5:
                return MavResult.DENIED  # a global home needs GPS, which a mine has not
            if not self.lpos_valid(now_s):
                return self._reject("Set home denied: no local position")
            self.home = (*self.pos, self.yaw)  # type: ignore[assignment]
            self.wants_home_sent = True
            return MavResult.ACCEPTED
        if command == MavCmd.REQUEST_MESSAGE:
            if int(p1) == MsgId.HOME_POSITION:
                if self.home is None:
                    return MavResult.FAILED
                self.wants_home_sent = True
                return MavResult.ACCEPTED
            return MavResult.DENIED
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

        Unlike a COMMAND, a setpoint to target system 0 is obeyed, as PX4's receiver does.
        """
        if target_system not in (0, self.system_id):
            return False
        if frame not in (MavFrame.LOCAL_NED, MavFrame.BODY_NED):
            return False
        use_pos = not type_mask & PositionTargetMask.POSITION
        use_vel = not type_mask & PositionTargetMask.VELOCITY
        if not (use_pos or use_vel):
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
        self.setpoint_yaw = None if type_mask & PositionTargetMask.YAW_IGNORE else yaw
        self.last_setpoint_s = now_s
        return True

    def inject_mode(self, mode: Px4Mode, reason: str = "") -> None:
        """A mode change nobody asked for (an RC switch, a failsafe of another cause)."""
        self._enter(mode)
        if reason:
            self.say(_WARNING, reason)

    def say(self, severity: int, text: str) -> None:
        self.outbox.append(Statustext(severity, text[:50]))

    # -- commander ------------------------------------------------------------------------------
    def _reject(self, text: str) -> int:
        self.say(_CRITICAL, text)
        return MavResult.TEMPORARILY_REJECTED

    def _arm(self, now_s: float) -> int:
        if self.armed:
            return MavResult.ACCEPTED
        if not self.lpos_valid(now_s):
            return self._reject("Arming denied: no local position")
        if self.mode is Px4Mode.OFFBOARD and not self.offboard_signal_ok(now_s):
            return self._reject("Arming denied: no offboard signal")
        self.armed, self.armed_at_s, self.took_off, self.airborne = True, now_s, False, False
        self.landed_at_s = None
        if self.home is None or self.landed_state == LandedState.ON_GROUND:
            # PX4 sets home where it arms.
            self.home = (*self.pos, self.yaw)  # type: ignore[assignment]
            self.wants_home_sent = True
        self.hold_pos = tuple(self.pos)  # type: ignore[assignment]
        self.say(_INFO, "Armed by external command")
        return MavResult.ACCEPTED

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
        self.say(_INFO, text)

    def _set_mode(self, base_mode: int, p2: float, p3: float, now_s: float) -> int:
        if not base_mode & 1:  # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            return MavResult.ACCEPTED
        # PX4 casts the floats to uint8: a packed mode word (6 << 16) becomes main mode 0, which
        # matches no mode, and the command is ACCEPTED with nothing changed.
        main, sub = int(p2) & 0xFF, int(p3) & 0xFF
        wanted = Px4Mode.from_pair(main, sub)
        if wanted is None:
            return MavResult.ACCEPTED
        if wanted is Px4Mode.OFFBOARD and not self.offboard_signal_ok(now_s):
            return self._reject("Switching to Offboard is currently not available")
        if wanted is not Px4Mode.MANUAL and not self.lpos_valid(now_s):
            return self._reject(f"Switching to {wanted.name} denied: no local position")
        if wanted is not self.mode:
            self._enter(wanted)
        self.failsafe = None
        return MavResult.ACCEPTED

    def _enter(self, mode: Px4Mode) -> None:
        self.mode = mode
        self.hold_pos = tuple(self.pos)  # type: ignore[assignment]
        self.rtl_phase = "return"

    def _check_offboard(self, now_s: float) -> None:
        p = self.params
        if self.failsafe is not None:
            if self.offboard_signal_ok(now_s) and now_s < self.failsafe.action_at_s:
                self.failsafe = None
                self.mode = Px4Mode.OFFBOARD
                self.say(_INFO, "Offboard signal regained")
            elif now_s >= self.failsafe.action_at_s:
                self.failsafe = None
                action = {
                    "position": Px4Mode.AUTO_RTL,
                    "return": Px4Mode.AUTO_RTL,
                    "land": Px4Mode.AUTO_LAND,
                    "hold": Px4Mode.AUTO_LOITER,
                }[p.com_obl_rc_act]
                self._enter(action)
                self.say(_CRITICAL, f"Failsafe: offboard lost, {action.name}")
            return
        if self.mode is not Px4Mode.OFFBOARD or self.offboard_signal_ok(now_s):
            return
        if not self.armed:
            self._enter(Px4Mode.AUTO_LOITER)
            return
        self._enter(Px4Mode.AUTO_LOITER)
        self.failsafe = _Failsafe(now_s, now_s + p.com_fail_act_t_s)
        self.say(_CRITICAL, "Failsafe: offboard signal lost, holding")

    # -- dynamics -------------------------------------------------------------------------------
    def step(self, now_s: float) -> None:
        """Advance to ``now_s`` in physics steps of ``params.dt_s``."""
        while self.now_s + self.params.dt_s <= now_s:
            self.now_s += self.params.dt_s
            self._step_once(self.now_s)

    def _targets(self) -> tuple[Ned | None, Ned | None, bool]:
        """(position target, velocity target, landing) for the current mode."""
        if self.mode is Px4Mode.OFFBOARD:
            return self.setpoint_pos, self.setpoint_vel, False
        if self.mode is Px4Mode.AUTO_LAND:
            return self.hold_pos, None, True
        if self.mode is Px4Mode.AUTO_RTL and self.home is not None:
            home = (self.home[0], self.home[1], self.hold_pos[2])
            if self.rtl_phase == "return" and math.dist(self.pos[:2], home[:2]) < 0.3:
                self.rtl_phase = "land"
                self.hold_pos = home
            return (
                (self.hold_pos if self.rtl_phase == "land" else home),
                None,
                self.rtl_phase == "land",
            )
        return self.hold_pos, None, False

    def _desired_velocity(self) -> list[float]:
        p = self.params
        target, vel_sp, landing = self._targets()
        if target is not None:
            v = [p.pos_gain * (t - c) for t, c in zip(target, self.pos, strict=True)]
        elif vel_sp is not None:
            v = list(vel_sp)
        else:
            v = [0.0, 0.0, 0.0]
        if landing:
            v[2] = p.land_speed_mps
        h = math.hypot(v[0], v[1])
        if h > p.xy_vel_max_mps:
            v[0], v[1] = v[0] * p.xy_vel_max_mps / h, v[1] * p.xy_vel_max_mps / h
        v[2] = min(max(v[2], -p.z_vel_max_up_mps), p.z_vel_max_dn_mps)
        return v

    def _step_once(self, now_s: float) -> None:
        p = self.params
        self._check_offboard(now_s)
        if self.armed:
            want = self._desired_velocity()
            dv = [w - v for w, v in zip(want, self.vel, strict=True)]
            n = math.sqrt(sum(d * d for d in dv))
            limit = p.acc_max_mps2 * p.dt_s
            if n > limit:
                dv = [d * limit / n for d in dv]
            self.vel = [v + d for v, d in zip(self.vel, dv, strict=True)]
            if self.setpoint_yaw is not None and self.mode is Px4Mode.OFFBOARD:
                err = math.remainder(self.setpoint_yaw - self.yaw, math.tau)
                step = p.yaw_rate_max_rps * p.dt_s
                self.yaw = math.remainder(self.yaw + max(-step, min(step, err)), math.tau)
        else:
            # Motors off: gravity brings it down (a hard landing if it was in the air).
            self.vel = [0.0, 0.0, p.z_vel_max_dn_mps * 2 if self.pos[2] < 0 else 0.0]
        new = [c + v * p.dt_s for c, v in zip(self.pos, self.vel, strict=True)]
        if new[2] > 0.0:  # the ground of the local frame
            new[2], self.vel[2] = 0.0, 0.0
        if self.obstacle is not None and self.obstacle((new[0], new[1], new[2])):
            if not self.collided:
                self.say(_CRITICAL, "Collision: vehicle stopped")
            self.collided = True
            self.vel = [0.0, 0.0, 0.0]
        else:
            self.pos = new
        self._land_detector(now_s)

    def _land_detector(self, now_s: float) -> None:
        p = self.params
        height, climb = -self.pos[2], -self.vel[2]
        _, _, landing = self._targets() if self.armed else (None, None, False)
        if height < 0.05 and (not self.armed or climb < 0.1):
            state = LandedState.ON_GROUND
        elif landing or (self.took_off and climb < -0.2 and height < 0.5):
            state = LandedState.LANDING
        elif not self.took_off and height < 0.5:
            state = LandedState.TAKEOFF
        else:
            state = LandedState.IN_AIR
            self.took_off = True
        if state == LandedState.ON_GROUND and self.landed_state != LandedState.ON_GROUND:
            self.landed_at_s = now_s
        self.landed_state = state
        if not self.armed:
            return
        if state != LandedState.ON_GROUND:
            # PX4's commander: "Takeoff detected" as soon as the land detector says not landed.
            # From then on only COM_DISARM_LAND applies: a climbing vehicle is never disarmed.
            self.airborne = True
        if not self.airborne and now_s - self.armed_at_s > p.com_disarm_prflt_s:
            self._do_disarm("Disarmed by auto preflight disarming")
        elif (
            self.airborne
            and state == LandedState.ON_GROUND
            and self.landed_at_s is not None
            and now_s - self.landed_at_s > p.com_disarm_land_s
        ):
            self._do_disarm("Disarmed by landing")
