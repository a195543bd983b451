"""The emulated vehicle's motion: mode targets, PX4's speed limits, point-mass physics, the land
detector and auto-disarm, and the battery that drains while armed.

:class:`Motion` is the part of :class:`missionctl.emulator.vehicle.VehicleModel` that moves; it
reads the model's state and calls its commander hooks (``check_failsafes``, ``takeoff_done``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from missionctl.emulator.params import Px4Params
from missionctl.mavlink import LandedState, MavSeverity, Ned, Px4Mode

__all__ = ["Motion"]

_IDLE_CURRENT_A = 0.3
"""Battery current while disarmed: the autopilot and the companion computer."""
_AT_HOME_M = 0.3


class Motion:
    """Physics of a PX4 quadrotor (mixed into :class:`VehicleModel`)."""

    params: Px4Params
    now_s: float
    pos: list[float]
    vel: list[float]
    yaw: float
    armed: bool
    armed_at_s: float
    took_off: bool
    airborne: bool
    landed_state: LandedState
    landed_at_s: float | None
    mode: Px4Mode
    home: tuple[float, float, float, float] | None
    setpoint_pos: Ned | None
    setpoint_vel: Ned | None
    setpoint_yaw: float | None
    hold_pos: Ned
    takeoff_z: float | None
    rtl_phase: str
    collided: bool
    consumed_mah: float
    obstacle: Callable[[Ned], bool] | None

    def say(self, severity: int, text: str) -> None: ...
    def check_failsafes(self, now_s: float) -> None: ...
    def takeoff_done(self, now_s: float) -> None: ...
    def _do_disarm(self, text: str) -> None: ...

    def step(self, now_s: float) -> None:
        """Advance to ``now_s`` in physics steps of ``params.dt_s``."""
        while self.now_s + self.params.dt_s <= now_s:
            self.now_s += self.params.dt_s
            self._step_once(self.now_s)

    def attitude(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) [rad]: the tilt that the horizontal velocity error asks for."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        forward = c * self.vel[0] + s * self.vel[1]
        right = -s * self.vel[0] + c * self.vel[1]
        return (math.atan(right / 20.0), -math.atan(forward / 20.0), self.yaw)

    def _targets(self) -> tuple[Ned | None, Ned | None, bool]:
        """(position target, velocity target, landing) for the current mode."""
        if self.mode is Px4Mode.OFFBOARD:
            return self.setpoint_pos, self.setpoint_vel, False
        if self.mode is Px4Mode.AUTO_LAND:
            return self.hold_pos, None, True
        if self.mode is Px4Mode.AUTO_RTL and self.home is not None:
            return self._rtl_target()
        return self.hold_pos, None, False

    def _rtl_target(self) -> tuple[Ned | None, Ned | None, bool]:
        # PX4's Return: climb to RTL_RETURN_ALT above home (if lower), fly home there, land.
        assert self.home is not None
        return_z = min(self.hold_pos[2], self.home[2] - self.params.rtl_return_alt_m)
        if self.rtl_phase == "climb":
            if abs(self.pos[2] - return_z) < 0.3 or self.collided:
                self.rtl_phase = "return"
            return (self.hold_pos[0], self.hold_pos[1], return_z), None, False
        home = (self.home[0], self.home[1], return_z)
        if self.rtl_phase == "return":
            if math.dist(self.pos[:2], home[:2]) < _AT_HOME_M:
                self.rtl_phase = "land"
            return home, None, False
        return home, None, True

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
        # OFFBOARD is capped by MPC_XY_VEL_MAX; the auto modes fly at MPC_XY_CRUISE.
        limit = p.xy_vel_max_mps
        if self.mode is not Px4Mode.OFFBOARD:
            limit = min(limit, p.xy_cruise_mps)
        h = math.hypot(v[0], v[1])
        if h > limit:
            v[0], v[1] = v[0] * limit / h, v[1] * limit / h
        v[2] = min(max(v[2], -p.z_vel_max_up_mps), p.z_vel_max_dn_mps)
        return v

    def _step_once(self, now_s: float) -> None:
        p = self.params
        self.check_failsafes(now_s)
        current = p.hover_current_a if self.armed else _IDLE_CURRENT_A
        self.consumed_mah += current * p.dt_s * 1000.0 / 3600.0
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
                self.say(MavSeverity.CRITICAL, "Collision: vehicle stopped")
            self.collided = True
            self.vel = [0.0, 0.0, 0.0]
        else:
            self.pos = new
        if (
            self.mode is Px4Mode.AUTO_TAKEOFF
            and self.takeoff_z is not None
            and abs(self.pos[2] - self.takeoff_z) < 0.1
        ):
            self.takeoff_z = None
            self.takeoff_done(now_s)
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
        prflt, land = p.com_disarm_prflt_s, p.com_disarm_land_s
        if not self.airborne and prflt >= 0 and now_s - self.armed_at_s > prflt:
            self._do_disarm("Disarmed by auto preflight disarming")
        elif (
            self.airborne
            and land >= 0
            and state == LandedState.ON_GROUND
            and self.landed_at_s is not None
            and now_s - self.landed_at_s > land
        ):
            self._do_disarm("Disarmed by landing")
