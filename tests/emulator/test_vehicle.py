"""The emulator's PX4 rules, on the state machine alone (explicit times, no sockets)."""

from __future__ import annotations

import math

import pytest

from missionctl.emulator import Px4Params, VehicleModel
from missionctl.emulator.params import OffboardLossAction
from missionctl.mavlink import LandedState, MavCmd, MavResult, Px4Mode, custom_mode_word
from missionctl.mavlink.modes import Profile

LOCAL_NED, BODY_NED, LOCAL_ENU = 1, 8, 4
POSITION_YAW = 2552


def booted(profile: Profile = "gps-denied", **params: object) -> VehicleModel:
    """A vehicle whose estimator has a local position (2 s after boot)."""
    m = VehicleModel(system_id=1, params=Px4Params(**params), profile=profile)  # type: ignore[arg-type]
    m.step(2.0)
    return m


def setpoint(m: VehicleModel, ned: tuple[float, float, float], t: float, **kw: object) -> bool:
    args: dict[str, object] = {
        "target_system": 1,
        "frame": LOCAL_NED,
        "type_mask": POSITION_YAW,
        "position": ned,
        "velocity": (0.0, 0.0, 0.0),
        "yaw": 0.0,
        "now_s": t,
    }
    args.update(kw)
    return m.handle_setpoint(**args)  # type: ignore[arg-type]


def stream(m: VehicleModel, ned: tuple[float, float, float], t0: float, t1: float) -> None:
    """Setpoints at 20 Hz from t0 to t1, stepping the physics along."""
    t = t0
    while t < t1:
        setpoint(m, ned, t)
        m.step(t)
        t = round(t + 0.05, 6)


def offboard(m: VehicleModel, t: float) -> int:
    return m.handle_command(MavCmd.DO_SET_MODE, (1, 6, 0, 0, 0, 0, 0), t)


def arm(m: VehicleModel, t: float) -> int:
    return m.handle_command(MavCmd.COMPONENT_ARM_DISARM, (1, 0, 0, 0, 0, 0, 0), t)


def test_custom_mode_word_is_sub_main_packed() -> None:
    assert custom_mode_word(Px4Mode.OFFBOARD) == 6 << 16
    assert custom_mode_word(Px4Mode.AUTO_LOITER) == (3 << 24) | (4 << 16)


def test_arming_is_refused_without_local_position() -> None:
    m = VehicleModel(system_id=1, profile="gps")
    m.step(1.0)
    assert arm(m, 1.0) == MavResult.TEMPORARILY_REJECTED
    assert not m.armed
    assert m.outbox[-1].text == "Arming denied: No valid local position estimate"
    m.step(2.5)
    assert arm(m, 2.5) == MavResult.ACCEPTED
    assert m.armed


def test_auto_disarm_without_takeoff_after_10_s() -> None:
    m = booted("gps")
    arm(m, 2.0)
    m.step(11.9)
    assert m.armed
    m.step(12.1)
    assert not m.armed
    assert m.outbox[-1].text == "Disarmed by auto preflight disarming"


def test_a_climb_that_starts_before_the_preflight_disarm_is_never_disarmed() -> None:
    # PX4 counts "taken off" from the land detector's first "not landed", not from a height:
    # a vehicle still low in its climb when COM_DISARM_PRFLT runs out is flying, not disarmed.
    m = booted()
    stream(m, (0.0, 0.0, 0.0), 2.0, 2.5)
    assert offboard(m, 2.5) == MavResult.ACCEPTED
    assert arm(m, 2.5) == MavResult.ACCEPTED
    stream(m, (0.0, 0.0, 0.0), 2.5, 12.3)  # on the ground for 9.8 s
    assert m.armed and m.landed_state == LandedState.ON_GROUND
    stream(m, (0.0, 0.0, -2.0), 12.3, 12.6)
    assert m.landed_state == LandedState.TAKEOFF and -m.pos[2] < 0.5  # still low, past 10 s
    stream(m, (0.0, 0.0, -2.0), 12.6, 17.0)
    assert m.armed and m.landed_state == LandedState.IN_AIR
    assert "Disarmed by auto preflight disarming" not in [t.text for t in m.outbox]


def test_a_hop_that_lands_again_is_disarmed_as_a_landing() -> None:
    m = booted()
    stream(m, (0.0, 0.0, 0.0), 2.0, 2.5)
    assert offboard(m, 2.5) == MavResult.ACCEPTED
    assert arm(m, 2.5) == MavResult.ACCEPTED
    stream(m, (0.0, 0.0, -0.3), 2.5, 5.0)  # below the 0.5 m of the takeoff phase
    assert m.landed_state == LandedState.TAKEOFF
    stream(m, (0.0, 0.0, 0.0), 5.0, 9.0)
    assert m.landed_state == LandedState.ON_GROUND
    landed = m.landed_at_s
    assert landed is not None and landed < 9.0 - 2.0
    assert not m.armed
    assert m.outbox[-1].text == "Disarmed by landing"


def fly_up(m: VehicleModel, height_m: float = 2.0) -> float:
    """Stream, switch to OFFBOARD, arm and climb; return the time when steady in the air."""
    stream(m, (0.0, 0.0, 0.0), 2.0, 3.0)
    assert offboard(m, 3.0) == MavResult.ACCEPTED
    assert arm(m, 3.0) == MavResult.ACCEPTED
    stream(m, (0.0, 0.0, -height_m), 3.0, 9.0)
    assert m.landed_state == LandedState.IN_AIR
    return 9.0


def test_auto_disarm_2_s_after_landing() -> None:
    m = booted()
    t = fly_up(m)
    stream(m, (0.0, 0.0, 0.0), t, t + 5.0)  # descend in OFFBOARD to the ground
    assert m.landed_state == LandedState.ON_GROUND
    landed = m.landed_at_s
    assert landed is not None and m.armed
    stream(m, (0.0, 0.0, 0.0), t + 5.0, landed + 1.9)
    assert m.armed
    stream(m, (0.0, 0.0, 0.0), landed + 1.9, landed + 2.2)
    assert not m.armed
    assert m.outbox[-1].text == "Disarmed by landing"


def test_offboard_before_a_stream_is_temporarily_rejected() -> None:
    m = booted()
    assert offboard(m, 2.0) == MavResult.TEMPORARILY_REJECTED
    assert m.mode is Px4Mode.AUTO_LOITER
    assert m.outbox[-1].text == "Switching to Offboard is currently not available"
    setpoint(m, (0.0, 0.0, 0.0), 2.5)
    assert offboard(m, 3.4) == MavResult.ACCEPTED  # proof of life 0.9 s old
    assert m.mode is Px4Mode.OFFBOARD


def test_proof_of_life_expires_after_1_s() -> None:
    m = booted()
    setpoint(m, (0.0, 0.0, 0.0), 2.0)
    assert offboard(m, 3.01) == MavResult.TEMPORARILY_REJECTED


def test_packed_mode_word_is_accepted_and_ignored() -> None:
    m = booted()
    stream(m, (0.0, 0.0, 0.0), 2.0, 3.0)
    packed = float(custom_mode_word(Px4Mode.OFFBOARD))
    result = m.handle_command(MavCmd.DO_SET_MODE, (1, packed, 0, 0, 0, 0, 0), 3.0)
    assert result == MavResult.ACCEPTED
    assert m.mode is Px4Mode.AUTO_LOITER


@pytest.mark.parametrize(
    ("frame", "counts"), [(LOCAL_NED, True), (BODY_NED, True), (LOCAL_ENU, False), (0, False)]
)
def test_setpoints_only_in_local_and_body_ned(frame: int, counts: bool) -> None:
    m = booted()
    assert setpoint(m, (1.0, 0.0, -1.0), 2.0, frame=frame) is counts
    assert m.offboard_signal_ok(2.1) is counts


def test_setpoint_to_target_zero_is_obeyed_but_not_to_another_system() -> None:
    m = booted()
    assert setpoint(m, (0.0, 0.0, -1.0), 2.0, target_system=0)
    assert not setpoint(m, (0.0, 0.0, -1.0), 2.0, target_system=7)


def test_commands_need_the_exact_target_system() -> None:
    m = booted()
    assert m.targets_me(1, 1) and m.targets_me(1, 0)
    assert not m.targets_me(0, 1)  # broadcast: PX4 gives no ACK
    assert not m.targets_me(2, 1)


def test_offboard_loss_holds_5_s_then_returns_to_launch() -> None:
    m = booted("gps", rtl_return_alt_m=3.0)
    t = fly_up(m)
    # Stream stops at t. Lost after 1 s: hold; 5 s later: the default action, RTL.
    m.step(t + 0.9)
    assert m.mode is Px4Mode.OFFBOARD
    m.step(t + 1.1)
    assert m.mode is Px4Mode.AUTO_LOITER
    m.step(t + 5.9)
    assert m.mode is Px4Mode.AUTO_LOITER
    m.step(t + 6.3)
    assert m.mode is Px4Mode.AUTO_RTL
    heights = []
    for i in range(1, 240):
        m.step(t + 6.3 + i * 0.1)
        heights.append(-m.pos[2])
    assert max(heights) == pytest.approx(3.0, abs=0.3)  # climbed to RTL_RETURN_ALT first
    assert m.landed_state == LandedState.ON_GROUND
    assert not m.armed


def test_offboard_loss_action_follows_com_obl_rc_act() -> None:
    m = booted("gps", com_obl_rc_act=OffboardLossAction.LAND)
    t = fly_up(m)
    m.step(t + 6.3)
    assert m.mode is Px4Mode.AUTO_LAND


def test_stream_back_during_the_hold_returns_to_offboard() -> None:
    m = booted("gps")
    t = fly_up(m)
    m.step(t + 2.0)
    assert m.mode is Px4Mode.AUTO_LOITER
    stream(m, (0.0, 0.0, -2.0), t + 2.0, t + 2.2)
    assert m.mode is Px4Mode.OFFBOARD


def test_motion_respects_speed_and_acceleration_limits() -> None:
    m = booted(xy_vel_max_mps=2.0, acc_max_mps2=1.0)
    t = fly_up(m)
    speeds = []
    prev, prev_t = 0.0, m.now_s
    tt = t
    while tt < t + 20.0:
        setpoint(m, (30.0, 0.0, -2.0), tt)
        m.step(tt)
        speed = math.hypot(m.vel[0], m.vel[1])
        speeds.append(speed)
        # Speed grows at most 1 m/s^2 over the physics time that passed (plus float slack).
        assert speed - prev <= 1.0 * (m.now_s - prev_t) + 1e-6
        prev, prev_t = speed, m.now_s
        tt = round(tt + 0.05, 6)
    assert max(speeds) <= 2.0 + 1e-6
    assert max(speeds) > 1.9


def test_reported_position_has_seeded_centimetre_noise() -> None:
    a, b = booted(), booted()
    ra, rb = a.reported_position(), b.reported_position()
    assert ra == rb  # same seed, same noise
    assert 0 < max(abs(v) for v in ra[:3]) < 0.05


def test_collision_stops_the_vehicle_and_is_reported() -> None:
    m = booted()
    m.obstacle = lambda ned: ned[0] > 3.0  # rock 3 m north
    t = fly_up(m)
    stream(m, (10.0, 0.0, -2.0), t, t + 10.0)
    assert m.collided
    assert m.pos[0] <= 3.0
    assert any(s.text == "Collision: vehicle stopped" for s in m.outbox)


def test_nav_land_descends_and_disarms() -> None:
    m = booted()
    t = fly_up(m)
    assert m.handle_command(MavCmd.NAV_LAND, (0,) * 7, t) == MavResult.ACCEPTED
    assert m.mode is Px4Mode.AUTO_LAND
    m.step(t + 10.0)
    assert m.landed_state == LandedState.ON_GROUND
    assert not m.armed
