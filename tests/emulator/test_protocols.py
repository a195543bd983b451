"""The emulator's MAVLink services on the wire, with raw pymavlink as the GCS: parameters,
COMMAND_INT, AUTOPILOT_VERSION and PROTOCOL_VERSION, the empty mission, TIMESYNC, NaN
parameters, and messages the vehicle cannot handle (it goes on flying)."""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from missionctl.emulator import EmulatorFleet, free_udp_ports, start_fleet
from missionctl.mavlink import (
    REHEARSAL_MAX_STEP_S,
    MavCmd,
    MavMissionResult,
    MavParamType,
    MavResult,
    ScaledClock,
)
from missionctl.mavlink.codec import mavutil

NAN = math.nan


class Gcs:
    """A pymavlink GCS on the port one emulated vehicle sends to."""

    def __init__(self, fleet: EmulatorFleet, conn: Any) -> None:
        self.fleet, self.conn, self.clock = fleet, conn, fleet.clock
        self.server = fleet.vehicle(0)

    def wait(self, match: Callable[[Any], bool], limit_s: float = 5.0) -> Any:
        """The first message (clock seconds) for which ``match`` holds, or None."""
        t0 = self.clock.now_s()
        while self.clock.now_s() - t0 < limit_s:
            msg = self.conn.recv_match(blocking=True, timeout=0.05)
            if msg is not None and msg.get_type() != "BAD_DATA" and match(msg):
                return msg
        return None

    def ack(self, command: int, limit_s: float = 3.0) -> int | None:
        msg = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, limit_s)
        return None if msg is None else int(msg.result)

    def command(self, command: int, *params: float) -> int | None:
        full = [float(p) for p in params] + [NAN] * (7 - len(params))
        self.conn.mav.command_long_send(1, 1, command, 0, *full)
        return self.ack(command)


@pytest.fixture(scope="module")
def gcs() -> Iterator[Gcs]:
    clock = ScaledClock(5.0, max_step_s=REHEARSAL_MAX_STEP_S)
    (port,) = free_udp_ports(1)
    # The common dialect: PROTOCOL_VERSION is registered there (pymavlink 2.4.50 lacks it).
    conn = mavutil().mavlink_connection(
        f"udpin:127.0.0.1:{port}", source_system=255, dialect="common"
    )
    errors: list[str] = []
    fleet = start_fleet(1, clock=clock, gcs_ports=[port], on_error=errors.append)
    g = Gcs(fleet, conn)
    try:
        assert g.wait(lambda m: m.get_type() == "HEARTBEAT") is not None  # the port is known
        yield g
    finally:
        conn.close()
        fleet.stop()


def _as_int(value: float) -> int:
    return int(struct.unpack("<i", struct.pack("<f", value))[0])


def test_the_parameter_list_has_px4s_names_types_and_defaults(gcs: Gcs) -> None:
    gcs.conn.mav.param_request_list_send(1, 1)
    got: dict[str, Any] = {}
    while (msg := gcs.wait(lambda m: m.get_type() == "PARAM_VALUE", 2.0)) is not None:
        got[msg.param_id] = msg
        if len(got) == msg.param_count:
            break
    assert {"COM_OF_LOSS_T", "COM_OBL_RC_ACT", "COM_DISARM_PRFLT", "COM_DISARM_LAND",
            "MIS_TAKEOFF_ALT", "MPC_XY_VEL_MAX", "MPC_Z_VEL_MAX_UP", "RTL_RETURN_ALT",
            "NAV_DLL_ACT", "COM_RC_IN_MODE"} <= set(got)  # fmt: skip
    assert sorted(m.param_index for m in got.values()) == list(range(len(got)))
    floats = {"COM_OF_LOSS_T": 1.0, "MIS_TAKEOFF_ALT": 2.5, "RTL_RETURN_ALT": 60.0,
              "MPC_XY_VEL_MAX": 12.0, "MPC_Z_VEL_MAX_UP": 3.0, "COM_DISARM_PRFLT": 10.0}  # fmt: skip
    for name, value in floats.items():
        assert got[name].param_type == MavParamType.REAL32
        assert got[name].param_value == pytest.approx(value)
    ints = {"COM_OBL_RC_ACT": 0, "NAV_DLL_ACT": 0, "COM_RC_IN_MODE": 3}
    for name, value in ints.items():
        assert got[name].param_type == MavParamType.INT32
        assert _as_int(got[name].param_value) == value  # bytewise, as PX4 encodes it


def test_param_set_changes_the_vehicle_and_a_bad_value_is_refused(gcs: Gcs) -> None:
    gcs.conn.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", 4.0, MavParamType.REAL32)
    echo = gcs.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "MIS_TAKEOFF_ALT")
    assert echo is not None and echo.param_value == pytest.approx(4.0)
    assert gcs.server.call(lambda m: m.params.mis_takeoff_alt_m) == 4.0
    land = struct.unpack("<f", struct.pack("<i", 4))[0]
    gcs.conn.mav.param_set_send(1, 1, b"COM_OBL_RC_ACT", land, MavParamType.INT32)
    assert gcs.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "COM_OBL_RC_ACT")
    assert int(gcs.server.call(lambda m: m.params.com_obl_rc_act)) == 4
    # NaN, out of range, and the wrong type: the old value stays, and the answer says so.
    for value, kind in ((NAN, MavParamType.REAL32), (5000.0, MavParamType.REAL32),
                        (4.0, MavParamType.INT32)):  # fmt: skip
        gcs.conn.mav.param_set_send(1, 1, b"MIS_TAKEOFF_ALT", value, kind)
        echo = gcs.wait(lambda m: m.get_type() == "PARAM_VALUE" and m.param_id == "MIS_TAKEOFF_ALT")
        assert echo is not None and echo.param_value == pytest.approx(4.0)
    gcs.conn.mav.param_request_read_send(1, 1, b"", 0)  # by index
    first = gcs.wait(lambda m: m.get_type() == "PARAM_VALUE")
    assert first is not None and first.param_index == 0
    gcs.server.set_param("MIS_TAKEOFF_ALT", 2.5)
    gcs.server.set_param("COM_OBL_RC_ACT", 0)


def test_autopilot_and_protocol_version_on_request(gcs: Gcs) -> None:
    gcs.conn.mav.command_long_send(1, 1, MavCmd.REQUEST_MESSAGE, 0, 148, *[NAN] * 6)
    version = gcs.wait(lambda m: m.get_type() == "AUTOPILOT_VERSION")
    assert version is not None and version.flight_sw_version >> 24 == 1
    assert version.capabilities & 8 and version.capabilities & 16  # COMMAND_INT, bytewise params
    gcs.conn.mav.command_long_send(1, 1, MavCmd.REQUEST_PROTOCOL_VERSION, 0, 1, *[0.0] * 6)
    proto = gcs.wait(lambda m: m.get_type() == "PROTOCOL_VERSION")
    assert proto is not None and proto.version == 200


def test_command_int_is_answered_like_command_long(gcs: Gcs) -> None:
    gcs.conn.mav.command_int_send(1, 1, 0, MavCmd.REQUEST_MESSAGE, 0, 0, 148, 0, 0, 0, 0, 0, 0)
    assert gcs.ack(MavCmd.REQUEST_MESSAGE) == MavResult.ACCEPTED
    gcs.conn.mav.command_int_send(1, 1, 0, 31000, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    assert gcs.ack(31000) == MavResult.UNSUPPORTED


def test_the_mission_is_empty(gcs: Gcs) -> None:
    gcs.conn.mav.mission_request_list_send(1, 1, 0)
    count = gcs.wait(lambda m: m.get_type() == "MISSION_COUNT")
    assert count is not None and count.count == 0 and count.target_system == 255
    gcs.conn.mav.mission_clear_all_send(1, 1, 0)
    ack = gcs.wait(lambda m: m.get_type() == "MISSION_ACK")
    assert ack is not None and ack.type == MavMissionResult.ACCEPTED


def test_timesync_is_answered(gcs: Gcs) -> None:
    gcs.conn.mav.timesync_send(0, 123456789)
    sync = gcs.wait(lambda m: m.get_type() == "TIMESYNC" and m.ts1 == 123456789)
    assert sync is not None and sync.tc1 > 0


def test_nan_and_inf_in_every_command_never_kill_the_vehicle(gcs: Gcs) -> None:
    for command in MavCmd:
        if command is MavCmd.PREFLIGHT_REBOOT_SHUTDOWN:
            continue
        for value in (NAN, math.inf):
            gcs.conn.mav.command_long_send(1, 1, command, 0, *[value] * 7)
    gcs.conn.mav.set_position_target_local_ned_send(
        0, 1, 1, 1, 2552, NAN, math.inf, NAN, 0, 0, 0, 0, 0, 0, NAN, 0
    )
    t0 = gcs.clock.now_s()
    assert gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and gcs.clock.now_s() > t0 + 1.5)
    assert gcs.server.error is None and list(gcs.server.errors) == []
    assert all(math.isfinite(v) for v in gcs.server.call(lambda m: m.pos))


def test_a_message_that_raises_is_reported_with_it_and_the_vehicle_goes_on(gcs: Gcs) -> None:
    def broken(*args: object, **kwargs: object) -> bool:
        raise ZeroDivisionError("a bug in a handler")

    seen = len(gcs.server.errors)
    original = gcs.server.model.handle_setpoint
    gcs.server.call(lambda m: setattr(m, "handle_setpoint", broken))
    try:
        gcs.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, 1, 2552, 1, 2, 3, 0, 0, 0, 0, 0, 0, 0, 0
        )
        assert gcs.wait(lambda m: len(gcs.server.errors) > seen) is not None
    finally:
        gcs.server.call(lambda m: setattr(m, "handle_setpoint", original))
    error = gcs.server.errors[-1]
    assert "ZeroDivisionError('a bug in a handler') handling" in error
    assert "SET_POSITION_TARGET_LOCAL_NED" in error and error.endswith("(it goes on)")
    t0 = gcs.clock.now_s()
    assert gcs.wait(lambda m: m.get_type() == "HEARTBEAT" and gcs.clock.now_s() > t0 + 1.0)
    assert gcs.server.error is None
