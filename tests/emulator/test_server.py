"""The emulator on the wire: PX4's messages, fields and rates, ACK addressing, STATUSTEXT."""

from __future__ import annotations

import collections
from collections.abc import Iterator
from typing import Any

import pytest

from missionctl.emulator import free_udp_ports, start_fleet
from missionctl.mavlink import (
    REHEARSAL_MAX_STEP_S,
    MavCmd,
    MavResult,
    Px4Mode,
    ScaledClock,
    custom_mode_word,
)
from missionctl.mavlink.codec import mavutil

SCALE = 5.0
#: Rates are measured slower: like PX4, the emulator skips a message that is more than a period
#: late instead of bursting, and at 5x a 30 Hz period is 7 ms of wall time, less than a loaded
#: 2-core machine's scheduling delay. At 2x it is 17 ms.
RATE_SCALE = 2.0


@pytest.fixture
def wire(request: pytest.FixtureRequest) -> Iterator[tuple[Any, ScaledClock]]:
    """A raw pymavlink GCS socket with one emulated vehicle (system id 1) sending to it.

    Both in this process, on a rehearsal's elastic clock: rates are PX4 time, which a stall of
    the whole process (a loaded machine) pauses rather than skips. ``request.param`` is
    (time scale, profile).
    """
    scale, profile = getattr(request, "param", (SCALE, "gps-denied"))
    clock = ScaledClock(scale, max_step_s=REHEARSAL_MAX_STEP_S)
    (port,) = free_udp_ports(1)
    conn = mavutil().mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    fleet = start_fleet(1, clock=clock, gcs_ports=[port], profile=profile)
    try:
        yield conn, clock
    finally:
        conn.close()
        fleet.stop()


def collect(conn: Any, clock: ScaledClock, seconds: float) -> list[Any]:
    out = []
    t0 = clock.now_s()
    while clock.now_s() - t0 < seconds:
        msg = conn.recv_match(blocking=True, timeout=0.05)
        if msg is not None:
            out.append(msg)
    return out


@pytest.mark.parametrize("wire", [(RATE_SCALE, "gps-denied")], indirect=True)
def test_messages_and_rates(wire: tuple[Any, ScaledClock]) -> None:
    conn, clock = wire
    collect(conn, clock, 2.5)  # the estimator needs 2 s before LOCAL_POSITION_NED flows
    msgs = collect(conn, clock, 4.0)
    count = collections.Counter(m.get_type() for m in msgs)
    assert 3 <= count["HEARTBEAT"] <= 5  # 1 Hz
    assert 90 <= count["LOCAL_POSITION_NED"] <= 150  # 30 Hz
    assert 60 <= count["ATTITUDE"] <= 100 and 60 <= count["ATTITUDE_QUATERNION"] <= 100  # 20 Hz
    assert count["EXTENDED_SYS_STATE"] >= 10
    for once_a_second in ("SYS_STATUS", "BATTERY_STATUS", "SYSTEM_TIME"):
        assert 3 <= count[once_a_second] <= 5, once_a_second
    # GPS-denied: no global position, and no HOME_POSITION (PX4's home has no global part).
    assert count["HOME_POSITION"] == 0 and count["GLOBAL_POSITION_INT"] == 0
    hb = next(m for m in msgs if m.get_type() == "HEARTBEAT")
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert (hb.type, hb.autopilot) == (2, 12)  # quadrotor, PX4
    assert hb.base_mode & 1 and not hb.base_mode & 128  # custom mode, disarmed
    assert hb.custom_mode == custom_mode_word(Px4Mode.AUTO_LOITER)
    ess = next(m for m in msgs if m.get_type() == "EXTENDED_SYS_STATE")
    assert ess.landed_state == 1  # on ground
    status = next(m for m in msgs if m.get_type() == "SYS_STATUS")
    vision, gps, prearm = 128, 32, 1 << 28
    assert (
        status.onboard_control_sensors_health & vision
        and not status.onboard_control_sensors_present & gps
    )
    assert status.onboard_control_sensors_present & prearm
    assert not status.onboard_control_sensors_health & prearm  # no arming in Hold without GPS
    battery = next(m for m in msgs if m.get_type() == "BATTERY_STATUS")
    assert battery.voltages[0] > 4000 and 95 <= battery.battery_remaining <= 100


@pytest.mark.parametrize("wire", [(RATE_SCALE, "gps")], indirect=True)
def test_the_gps_profile_has_a_global_position_and_home(wire: tuple[Any, ScaledClock]) -> None:
    conn, clock = wire
    collect(conn, clock, 2.5)
    msgs = collect(conn, clock, 3.0)
    count = collections.Counter(m.get_type() for m in msgs)
    assert count["HOME_POSITION"] >= 1 and count["GLOBAL_POSITION_INT"] >= 10
    home = next(m for m in msgs if m.get_type() == "HOME_POSITION")
    assert abs(home.latitude / 1e7 - 47.397742) < 1e-4
    status = next(m for m in msgs if m.get_type() == "SYS_STATUS")
    healthy = status.onboard_control_sensors_health
    assert healthy & 32 and healthy & (1 << 28)  # GPS healthy, armable (in Hold)


def test_ack_is_addressed_to_the_sender_and_rejections_explain(
    wire: tuple[Any, ScaledClock],
) -> None:
    conn, clock = wire
    collect(conn, clock, 2.5)
    conn.mav.command_long_send(1, 1, MavCmd.DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0)
    msgs = collect(conn, clock, 1.0)
    ack = next(m for m in msgs if m.get_type() == "COMMAND_ACK")
    assert (ack.command, ack.result) == (MavCmd.DO_SET_MODE, MavResult.TEMPORARILY_REJECTED)
    assert (ack.target_system, ack.target_component) == (255, 0)
    texts = [m.text for m in msgs if m.get_type() == "STATUSTEXT"]
    assert "Switching to Offboard is currently not available" in texts


@pytest.mark.parametrize("wire", [(RATE_SCALE, "gps-denied")], indirect=True)
def test_set_message_interval_changes_a_rate(wire: tuple[Any, ScaledClock]) -> None:
    conn, clock = wire
    collect(conn, clock, 2.5)
    conn.mav.command_long_send(1, 1, MavCmd.SET_MESSAGE_INTERVAL, 0, 32, 1e5, 0, 0, 0, 0, 0)
    collect(conn, clock, 0.5)
    count = collections.Counter(m.get_type() for m in collect(conn, clock, 4.0))
    assert 30 <= count["LOCAL_POSITION_NED"] <= 50  # 10 Hz now


def test_an_exception_in_the_emulator_silences_it_without_a_traceback(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import threading
    import time

    escaped: list[object] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: escaped.append(args.exc_value))
    (port,) = free_udp_ports(1)
    with start_fleet(1, clock=ScaledClock(SCALE), gcs_ports=[port]) as fleet:
        server = fleet.vehicle(0)

        def broken(now_s: float) -> None:
            raise ZeroDivisionError("physics")

        server.call(lambda m: setattr(m, "step", broken))
        deadline = time.monotonic() + 5.0
        while server.error is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert server.error == "px4-emulator-1: ZeroDivisionError('physics')"
        sent = server.packets_out
        time.sleep(0.2)
        assert server.packets_out == sent  # silent, like a crashed autopilot
    assert escaped == []
