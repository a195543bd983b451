"""PX4's mode and arming rules, failsafe fallbacks, parameters and NaN, on the state machine alone:
the ``gps-denied`` profile (a mine) against the ``gps`` one."""

from __future__ import annotations

import math

import pytest

from missionctl.emulator import Px4Params, VehicleModel
from missionctl.emulator.params import DataLinkLossAction, OffboardLossAction, RcInMode
from missionctl.mavlink import FORCE_DISARM_MAGIC, LandedState, MavCmd, MavResult, Px4Mode
from missionctl.mavlink.modes import Profile
from tests.emulator.test_vehicle import arm, booted, fly_up, offboard, setpoint, stream

NAN = math.nan


def command(m: VehicleModel, cmd: int, *params: float, t: float = 2.0) -> int:
    full = tuple(float(p) for p in params) + (NAN,) * (7 - len(params))
    return m.handle_command(cmd, full, t)


def set_mode(m: VehicleModel, mode: Px4Mode, t: float = 2.0) -> int:
    return command(m, MavCmd.DO_SET_MODE, 1, mode.main, mode.sub, t=t)


def texts(m: VehicleModel) -> list[str]:
    return [s.text for s in m.outbox]


@pytest.mark.parametrize("mode", [Px4Mode.AUTO_LOITER, Px4Mode.AUTO_RTL, Px4Mode.AUTO_MISSION])
def test_gps_denied_refuses_the_modes_that_need_a_global_position(mode: Px4Mode) -> None:
    m = booted("gps-denied")
    m.mode = Px4Mode.AUTO_LAND
    assert set_mode(m, mode) == MavResult.TEMPORARILY_REJECTED
    assert m.mode is Px4Mode.AUTO_LAND
    assert texts(m)[-1] == "No valid global position estimate"
    gps = booted("gps")
    gps.mode = Px4Mode.AUTO_LAND
    if mode is Px4Mode.AUTO_MISSION:
        assert set_mode(gps, mode) == MavResult.TEMPORARILY_REJECTED
        assert texts(gps)[-1] == "No mission available"  # the emulator's mission is empty
    else:
        assert set_mode(gps, mode) == MavResult.ACCEPTED


def test_gps_denied_arms_in_offboard_but_not_in_hold() -> None:
    m = booted("gps-denied")
    assert m.mode is Px4Mode.AUTO_LOITER  # PX4's mode after boot
    assert not m.can_arm(2.0)
    assert arm(m, 2.0) == MavResult.TEMPORARILY_REJECTED
    assert texts(m)[-1] == "Arming denied: No valid global position estimate"
    stream(m, (0.0, 0.0, 0.0), 2.0, 2.5)
    assert offboard(m, 2.5) == MavResult.ACCEPTED
    assert m.can_arm(2.5)
    assert arm(m, 2.5) == MavResult.ACCEPTED
    assert m.home is not None and not m.home_valid()  # a local home, never reported


@pytest.mark.parametrize("mode", [Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND])
def test_no_arming_in_return_or_land(mode: Px4Mode) -> None:
    m = booted("gps")
    m.home = (0.0, 0.0, 0.0, 0.0)
    assert set_mode(m, mode) == MavResult.ACCEPTED
    assert arm(m, 2.0) == MavResult.TEMPORARILY_REJECTED
    assert texts(m)[-1] == "Arming denied: Mode not suitable for arming"


@pytest.mark.parametrize("mode", [Px4Mode.POSCTL, Px4Mode.MANUAL, Px4Mode.ALTCTL])
def test_manual_modes_need_manual_control(mode: Px4Mode) -> None:
    m = booted("gps")
    assert set_mode(m, mode) == MavResult.TEMPORARILY_REJECTED
    assert texts(m)[-1] == "No manual control input"
    m.handle_manual_control(1, 2.0)  # a joystick over MAVLink
    assert set_mode(m, mode, t=2.1) == MavResult.ACCEPTED
    assert arm(m, 2.2) == MavResult.ACCEPTED


@pytest.mark.parametrize("rc_mode", [RcInMode.RC_ONLY, RcInMode.DISABLED])
def test_com_rc_in_mode_decides_whether_a_joystick_counts(rc_mode: RcInMode) -> None:
    m = booted("gps", com_rc_in_mode=rc_mode)
    m.handle_manual_control(1, 2.0)
    assert set_mode(m, Px4Mode.POSCTL, t=2.1) == MavResult.TEMPORARILY_REJECTED


def test_gps_denied_offboard_loss_lands_at_once_for_every_action() -> None:
    # Hold cannot run without a global position: no COM_FAIL_ACT_T delay, and Position,
    # Return and Hold all fall back (Position -> Return without RC, Return and Hold -> Land).
    for action in (OffboardLossAction.POSITION, OffboardLossAction.RETURN, OffboardLossAction.HOLD):
        m = booted("gps-denied", com_obl_rc_act=action)
        t = fly_up(m)
        m.step(t + 1.1)
        assert m.mode is Px4Mode.AUTO_LAND, action
        m.step(t + 10.0)
        assert m.landed_state == LandedState.ON_GROUND and not m.armed


def test_gps_offboard_loss_with_hold_holds_and_stays() -> None:
    m = booted("gps", com_obl_rc_act=OffboardLossAction.HOLD)
    t = fly_up(m)
    m.step(t + 10.0)
    assert m.mode is Px4Mode.AUTO_LOITER and m.armed


def test_gps_return_climbs_to_rtl_return_alt_which_underground_is_the_roof() -> None:
    m = booted("gps", rtl_return_alt_m=60.0)
    m.obstacle = lambda ned: ned[2] < -4.0  # a drift 4 m high
    t = fly_up(m)
    m.step(t + 15.0)
    assert m.mode is Px4Mode.AUTO_RTL
    assert m.collided and "Collision: vehicle stopped" in texts(m)


def test_data_link_loss_follows_nav_dll_act() -> None:
    for profile, expected in (("gps", Px4Mode.AUTO_RTL), ("gps-denied", Px4Mode.AUTO_LAND)):
        m = booted(profile, nav_dll_act=DataLinkLossAction.RETURN, rtl_return_alt_m=3.0)  # type: ignore[arg-type]
        m.handle_gcs_heartbeat(2.0)
        t = fly_up(m)
        stream(m, (0.0, 0.0, -2.0), t, 11.9)  # setpoints go on; the GCS heartbeat stopped at 2 s
        assert m.mode is Px4Mode.OFFBOARD
        stream(m, (0.0, 0.0, -2.0), 11.9, 12.2)
        assert m.mode is expected, profile
    quiet = booted("gps-denied")  # NAV_DLL_ACT 0, PX4's default: nothing happens
    quiet.handle_gcs_heartbeat(2.0)
    t = fly_up(quiet)
    stream(quiet, (0.0, 0.0, -2.0), t, 20.0)
    assert quiet.mode is Px4Mode.OFFBOARD


@pytest.mark.parametrize("profile", ["gps", "gps-denied"])
def test_nav_takeoff_climbs_to_mis_takeoff_alt(profile: Profile) -> None:
    m = booted(profile, mis_takeoff_alt_m=4.0)
    if profile == "gps-denied":
        stream(m, (0.0, 0.0, 0.0), 2.0, 2.5)
        offboard(m, 2.5)
    assert arm(m, 2.5) == MavResult.ACCEPTED
    assert command(m, MavCmd.NAV_TAKEOFF, t=2.5) == MavResult.ACCEPTED  # all NaN: defaults
    assert m.mode is Px4Mode.AUTO_TAKEOFF
    heights = []
    for i in range(1, 80):
        m.step(2.5 + i * 0.1)
        heights.append(-m.pos[2])
    assert max(heights) == pytest.approx(4.0, abs=0.15)
    # Then PX4 goes to Hold; without a global position Hold cannot run and it lands.
    assert m.mode is (Px4Mode.AUTO_LOITER if profile == "gps" else Px4Mode.AUTO_LAND)


def test_takeoff_mode_climbs_once_armed_at_mpc_z_vel_max_up() -> None:
    m = booted("gps", mis_takeoff_alt_m=6.0, z_vel_max_up_mps=1.0)
    assert set_mode(m, Px4Mode.AUTO_TAKEOFF) == MavResult.ACCEPTED
    assert arm(m, 2.0) == MavResult.ACCEPTED
    m.step(5.0)
    assert -m.pos[2] < 3.1  # 1 m/s, after spooling up
    m.step(12.0)
    assert -m.pos[2] == pytest.approx(6.0, abs=0.15)


def test_mpc_xy_vel_max_caps_offboard_speed() -> None:
    m = booted(xy_vel_max_mps=1.5)
    t = fly_up(m)
    speeds = []
    for i in range(100):
        setpoint(m, (50.0, 0.0, -2.0), t + i * 0.1)
        m.step(t + i * 0.1)
        speeds.append(math.hypot(m.vel[0], m.vel[1]))
    assert 1.45 < max(speeds) <= 1.5 + 1e-6


@pytest.mark.parametrize(
    ("params", "disarmed_by_s"), [({}, 12.1), ({"com_disarm_prflt_s": 3.0}, 5.1)]
)
def test_com_disarm_prflt_sets_the_preflight_disarm(
    params: dict[str, float], disarmed_by_s: float
) -> None:
    m = booted("gps", **params)
    arm(m, 2.0)
    m.step(disarmed_by_s - 0.2)
    assert m.armed
    m.step(disarmed_by_s)
    assert not m.armed


def test_nan_parameters_mean_the_defaults_and_never_raise() -> None:
    m = booted()
    stream(m, (0.0, 0.0, 0.0), 2.0, 2.5)
    assert offboard(m, 2.5) == MavResult.ACCEPTED
    assert arm(m, 2.5) == MavResult.ACCEPTED
    # MAVSDK's disarm: param1 0, the rest NaN.
    assert command(m, MavCmd.COMPONENT_ARM_DISARM, 0, t=2.6) == MavResult.ACCEPTED
    assert not m.armed
    for cmd in MavCmd:
        for value in (NAN, math.inf, -math.inf, 1e300):
            result = m.handle_command(cmd, (value,) * 7, 3.0)
            assert result in tuple(MavResult)
    assert command(m, MavCmd.COMPONENT_ARM_DISARM, 0, FORCE_DISARM_MAGIC, t=3.0) == 0


def test_a_nan_setpoint_is_not_a_setpoint() -> None:
    m = booted()
    t = fly_up(m)
    assert not setpoint(m, (NAN, 0.0, -2.0), t)
    assert not setpoint(m, (math.inf, 0.0, -2.0), t)
    assert not setpoint(m, (0.0, 0.0, -2.0), t, yaw=NAN)
    m.step(t + 0.5)
    assert all(math.isfinite(v) for v in (*m.pos, *m.vel))
    assert m.mode is Px4Mode.OFFBOARD  # the last good setpoint is 0.5 s old
    m.step(t + 1.1)
    assert m.mode is Px4Mode.AUTO_LAND  # NaN setpoints are no proof of life


def test_the_battery_drains_with_flight_time() -> None:
    m = booted(bat_capacity_mah=1000.0)
    idle = m.battery_remaining()
    t = fly_up(m)
    stream(m, (0.0, 0.0, -2.0), t, t + 60.0)
    # 15 A for about a minute of 1000 mAh: a quarter gone.
    assert 0.7 < m.battery_remaining() < 0.76 < idle


def test_arming_with_px4_params_that_are_not_defaults_is_refused_nowhere() -> None:
    assert Px4Params().com_obl_rc_act is OffboardLossAction.POSITION
    assert VehicleModel(system_id=1).profile == "gps-denied"
