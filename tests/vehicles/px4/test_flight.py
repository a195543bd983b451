"""A whole single-vehicle flight through the Px4Vehicle API against the emulator on loopback."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from missionctl.errors import DispatchError
from missionctl.mavlink import Px4Mode, ScaledClock
from missionctl.outcome import Outcome
from tests.vehicles.px4.rig import ORIGIN, Rig


def test_set_home_arm_offboard_takeoff_goto_hold_land(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    assert v.ready() is None
    assert v.home_m() is None
    assert rig.drive(v.set_home) is Outcome.SUCCESS
    home = v.home_m()
    assert home is not None and math.dist(home, ORIGIN) < 0.1
    assert v.set_home() is Outcome.SUCCESS  # done stays done
    rig.fly_up(1.5)
    assert v.is_flying() and v.in_offboard() and v.is_armed()
    assert abs(v.position_m()[2] - (ORIGIN[2] + 1.5)) < 0.3
    for wp in [(14.0, 20.0, 2.5), (14.0, 23.0, 3.0), (11.0, 21.0, 2.5)]:
        assert rig.drive(lambda wp=wp: v.goto(wp)) is Outcome.SUCCESS
        assert math.dist(v.position_m(), wp) < 0.35
        assert v.goto(wp) is Outcome.SUCCESS
    v.hold()
    here = v.position_m()
    rig.pass_time(3.0)  # a dwell: nobody ticks, the stream keeps PX4 in OFFBOARD
    assert v.in_offboard() and v.fault() is None
    assert math.dist(v.position_m(), here) < 0.2
    assert rig.drive(v.land) is Outcome.SUCCESS
    assert v.is_landed() and not v.is_armed()
    assert math.dist(v.position_m()[:2], (11.0, 21.0)) < 0.3
    assert rig.model(lambda m: m.mode) is Px4Mode.AUTO_LAND
    assert v.fault() is None
    # The battery PX4 reports, drained by the flight.
    remaining = rig.model(lambda m: m.battery_remaining())
    assert rig.until(lambda: v.battery_fraction() is not None)
    assert abs((v.battery_fraction() or 0.0) - remaining) < 0.02 and remaining < 1.0


def test_the_vehicle_flies_again_after_landing(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    rig.fly_up(1.0)
    assert rig.drive(v.land) is Outcome.SUCCESS
    rig.fly_up(1.0)
    assert rig.drive(lambda: v.goto((12.0, 20.0, 2.0))) is Outcome.SUCCESS
    assert v.fault() is None


def test_wait_ready_names_the_missing_system_id(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(connect=False, system_id=3)
    try:
        rig.vehicle.wait_ready(2.0)
    except DispatchError as exc:
        assert "no HEARTBEAT from a PX4 with system id 3 (heard PX4 system ids [1])" in str(exc)
        assert str(exc).startswith("uav1 (system 3 on udpin:127.0.0.1:")
    else:
        raise AssertionError("a vehicle with another system id must not count as ready")


def test_a_port_in_use_is_refused_with_its_name() -> None:
    import socket

    from missionctl.vehicles.px4 import Px4Vehicle

    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as pymavlink binds
    holder.bind(("127.0.0.1", 0))
    port = holder.getsockname()[1]
    try:
        with pytest.raises(DispatchError) as err:
            Px4Vehicle(
                "uav1",
                url=f"udpin:127.0.0.1:{port}",
                system_id=1,
                origin_enu_m=(0.0, 0.0, 0.0),
                clock=ScaledClock(),
            )
    finally:
        holder.close()
    assert str(err.value) == (
        f"cannot listen on 'udpin:127.0.0.1:{port}': UDP port {port} is already in use by "
        "another process (another missionctl run, MAVSDK or a GCS?)"
    )


def test_land_while_closing_on_a_point_stops_there_first(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    rig.fly_up(1.0)
    goal = (ORIGIN[0] + 3.0, ORIGIN[1], ORIGIN[2] + 1.0)
    assert v.goto(goal) is Outcome.RUNNING
    # The moving setpoint (2 m/s) reaches the goal while the vehicle still lags behind.
    assert rig.until(lambda: v.streamer.target() == v.frame.to_ned(goal))
    assert math.dist(v.position_m(), goal) > 0.3
    assert rig.drive(v.land) is Outcome.SUCCESS
    assert math.dist(v.position_m()[:2], goal[:2]) < 0.15
