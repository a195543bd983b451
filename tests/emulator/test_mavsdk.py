"""A standard ground-station library against the emulator: MAVSDK-Python and its mavsdk_server
(the wheel's own engine) connect, see every health check pass, read and set parameters, arm,
take off, fly an offboard goto, land and disarm with its own NaN parameters. The vehicle must
stay alive throughout (MAVSDK's disarm killed it before NaN meant "default")."""

from __future__ import annotations

import asyncio
import math
import socket
import warnings
from collections.abc import AsyncIterator, Callable
from typing import Any, TypeVar

with warnings.catch_warnings():
    # 3.17 says the gRPC API moves to the name 'mavsdk-grpc'; pyproject pins mavsdk<4 for it.
    warnings.simplefilter("ignore", FutureWarning)
    from mavsdk import System
    from mavsdk.offboard import PositionNedYaw

from missionctl.emulator import free_udp_ports, start_fleet
from missionctl.mavlink import REHEARSAL_MAX_STEP_S, LandedState, Px4Mode, ScaledClock

#: MAVSDK keeps wall-clock timeouts; the vehicle's PX4 timers run twice as fast.
TIME_SCALE = 2.0
#: Wall seconds any one step may take (connecting starts mavsdk_server, a separate process).
STEP_S = 30.0

T = TypeVar("T")


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def first(stream: AsyncIterator[T], ok: Callable[[T], bool]) -> T:
    """The first item of a MAVSDK telemetry stream for which ``ok`` holds."""
    async for item in stream:
        if ok(item):
            return item
    raise AssertionError("the stream ended")


async def fly(port: int, server: Any) -> dict[str, Any]:
    drone = System(port=_free_tcp_port())  # its own mavsdk_server, on a free gRPC port
    await drone.connect(system_address=f"udpin://127.0.0.1:{port}")
    seen: dict[str, Any] = {}

    async def step(name: str, coro: Any) -> Any:
        seen[name] = await asyncio.wait_for(coro, STEP_S)
        return seen[name]

    await step("connected", first(drone.core.connection_state(), lambda s: s.is_connected))
    await step("health", first(drone.telemetry.health_all_ok(), bool))
    await step("takeoff_alt", drone.param.get_param_float("MIS_TAKEOFF_ALT"))
    await step("obl_rc_act", drone.param.get_param_int("COM_OBL_RC_ACT"))
    await drone.param.set_param_float("MIS_TAKEOFF_ALT", 3.0)
    await drone.param.set_param_float("COM_DISARM_LAND", -1.0)  # no auto-disarm: we disarm
    await step("takeoff_alt_set", drone.param.get_param_float("MIS_TAKEOFF_ALT"))

    await drone.action.arm()
    await drone.action.takeoff()
    await step("took_off", first(drone.telemetry.position(), lambda p: p.relative_altitude_m > 2.8))
    await drone.offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -3.0, 0.0))
    await drone.offboard.start()
    await drone.offboard.set_position_ned(PositionNedYaw(4.0, 2.0, -3.0, 90.0))
    await step(
        "goto",
        first(
            drone.telemetry.position_velocity_ned(),
            lambda p: math.dist((p.position.north_m, p.position.east_m), (4.0, 2.0)) < 0.3,
        ),
    )
    seen["mode_in_goto"] = server.call(lambda m: m.mode)
    await drone.offboard.stop()
    await drone.action.land()
    await step("landed", first(drone.telemetry.in_air(), lambda flying: not flying))
    await step("still_armed", first(drone.telemetry.armed(), bool))
    await drone.action.disarm()  # param1 0, the other six NaN
    await step("disarmed", first(drone.telemetry.armed(), lambda armed: not armed))
    return seen


def test_mavsdk_flies_and_disarms_the_emulator() -> None:
    (port,) = free_udp_ports(1)
    clock = ScaledClock(TIME_SCALE, max_step_s=REHEARSAL_MAX_STEP_S)
    # The gps profile: MAVSDK's health_all_ok wants a global position and a home.
    with start_fleet(1, clock=clock, gcs_ports=[port], profile="gps") as fleet:
        server = fleet.vehicle(0)
        seen = asyncio.run(fly(port, server))
        heartbeats = server.packets_out
        final = server.call(lambda m: (m.armed, m.landed_state, m.params.mis_takeoff_alt_m))
        assert server.error is None and list(server.errors) == []
    assert seen["health"] is True
    assert seen["takeoff_alt"] == 2.5 and seen["obl_rc_act"] == 0  # PX4's defaults
    assert seen["takeoff_alt_set"] == 3.0
    assert seen["mode_in_goto"] is Px4Mode.OFFBOARD
    assert final == (False, LandedState.ON_GROUND, 3.0)
    assert heartbeats > 0
