"""Loopback rig: an emulated PX4 and a dispatcher on free ports, compressed time; naive client."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest

from missionctl.emulator import EmulatorFleet, FaultPlan, start_fleet
from missionctl.emulator.fleet import free_udp_ports
from missionctl.mavlink import REHEARSAL_MAX_STEP_S, ScaledClock
from missionctl.outcome import Outcome
from missionctl.vehicles.px4 import Px4Vehicle

#: Emulator and dispatcher share this speed-up: 1 s of PX4 time is 0.2 s of wall time. Their
#: clock is a rehearsal's, elastic: a stall of the whole test process (a busy 2-core machine) is
#: a pause of PX4 time, not a jump past PX4's timers.
TIME_SCALE = 5.0
#: Mission-level rehearsals: the elastic clock slows them on a loaded machine, never PX4 timers.
MISSION_TIME_SCALE = 10.0


def rehearsal_clock() -> ScaledClock:
    return ScaledClock(TIME_SCALE, max_step_s=REHEARSAL_MAX_STEP_S)


ORIGIN = (10.0, 20.0, 1.0)


class Rig:
    """One emulated vehicle, its dispatcher, and helpers to drive non-blocking commands."""

    def __init__(self, fleet: EmulatorFleet, vehicle: Px4Vehicle, port: int) -> None:
        self.fleet = fleet
        self.vehicle = vehicle
        self.port = port
        self.clock = fleet.clock
        self.server = fleet.vehicle(0)

    def drive(self, fn: Callable[[], Outcome], limit_s: float = 30.0) -> Outcome:
        """Call ``fn`` every 0.1 s (clock time) until it is not RUNNING (or ``limit_s``)."""
        t0 = self.clock.now_s()
        while (outcome := fn()) is Outcome.RUNNING:
            if self.clock.now_s() - t0 > limit_s:
                return outcome
            self.clock.sleep(0.1)
        return outcome

    def until(self, predicate: Callable[[], object], limit_s: float = 10.0) -> bool:
        """Poll ``predicate`` every 0.05 s of clock time; True once it holds, False at the limit.

        Tests wait on conditions, never for a time: a loaded machine starves threads, and the
        rehearsal's elastic clock then advances less than the wall clock.
        """
        t0 = self.clock.now_s()
        while not predicate():
            if self.clock.now_s() - t0 > limit_s:
                return False
            self.clock.sleep(0.05)
        return True

    def pass_time(self, dt_s: float) -> None:
        """Let ``dt_s`` of clock time pass (to show that nothing happens meanwhile)."""
        t0 = self.clock.now_s()
        self.until(lambda: self.clock.now_s() - t0 >= dt_s, limit_s=dt_s + 1.0)

    def fly_up(self, height_m: float = 1.5) -> None:
        v = self.vehicle
        assert self.drive(v.set_home) is Outcome.SUCCESS, v.last_note("set_home")
        assert self.drive(v.arm) is Outcome.SUCCESS, v.last_note("arm")
        assert self.drive(v.set_offboard) is Outcome.SUCCESS, v.last_note("set_offboard")
        assert self.drive(lambda: v.takeoff(height_m)) is Outcome.SUCCESS, v.last_note("takeoff")

    def model(self, fn: Callable[[Any], Any]) -> Any:
        return self.server.call(fn)


@pytest.fixture
def make_rig() -> Iterator[Callable[..., Rig]]:
    """Factory: ``make_rig(faults=FaultPlan(...), **emulator kwargs)``; everything closed after."""
    opened: list[tuple[EmulatorFleet, Px4Vehicle | None]] = []

    def make(
        faults: FaultPlan | None = None,
        *,
        connect: bool = True,
        system_id: int = 1,
        client_key: bytes | None = None,
        **kw: Any,
    ) -> Rig:
        clock = rehearsal_clock()
        (port,) = free_udp_ports(1)
        fleet = start_fleet(
            1, clock=clock, gcs_ports=[port], spawns_enu_m=[ORIGIN], faults=faults, **kw
        )
        opened.append((fleet, None))
        vehicle = Px4Vehicle(
            "uav1",
            url=f"udpin:127.0.0.1:{port}",
            system_id=system_id,
            origin_enu_m=ORIGIN,
            clock=clock,
            speed_mps=2.0,
            vertical_speed_mps=1.0,
            signing_key=client_key if client_key is not None else kw.get("signing_key"),
        )
        opened[-1] = (fleet, vehicle)
        if connect:
            vehicle.wait_ready(20.0)
        return Rig(fleet, vehicle, port)

    yield make
    for fleet, vehicle in opened:
        if vehicle is not None:
            vehicle.close()
        fleet.stop()


class NaiveClient:
    """What a first attempt at PX4 offboard often looks like: raw pymavlink, no PX4 rules."""

    def __init__(self, port: int, clock: ScaledClock) -> None:
        from missionctl.mavlink.codec import mavutil

        self.clock = clock
        self.conn = mavutil().mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=255, source_component=190
        )
        self.heartbeat: Any = None

    def wait_heartbeat(self, limit_s: float = 10.0) -> Any:
        t0 = self.clock.now_s()
        while self.clock.now_s() - t0 < limit_s:
            msg = self.conn.recv_match(type="HEARTBEAT", blocking=True, timeout=0.1)
            if msg is not None:
                self.heartbeat = msg
                return msg
        raise AssertionError("no heartbeat")

    def command(self, command: int, *params: float, target: int = 1) -> int | None:
        """Send once and wait 2 s (clock) for the ACK; its result, or None if none came."""
        full = [float(p) for p in params] + [0.0] * (7 - len(params))
        self.conn.mav.command_long_send(target, 1, command, 0, *full)
        t0 = self.clock.now_s()
        while self.clock.now_s() - t0 < 2.0:
            msg = self.conn.recv_match(
                type=["COMMAND_ACK", "HEARTBEAT"], blocking=True, timeout=0.1
            )
            if msg is None:
                continue
            if msg.get_type() == "HEARTBEAT":
                self.heartbeat = msg
            elif msg.command == command:
                return int(msg.result)
        return None

    def setpoint(self, x: float, y: float, z: float) -> None:
        self.conn.mav.set_position_target_local_ned_send(
            0, 1, 1, 1, 2552, x, y, z, 0, 0, 0, 0, 0, 0, 0, 0
        )

    def stream(self, point: tuple[float, float, float], duration_s: float) -> None:
        t0 = self.clock.now_s()
        while self.clock.now_s() - t0 < duration_s:
            self.setpoint(*point)
            self.drain()
            self.clock.sleep(0.05)

    def drain(self) -> None:
        while (msg := self.conn.recv_match(blocking=False)) is not None:
            if msg.get_type() == "HEARTBEAT":
                self.heartbeat = msg

    def close(self) -> None:
        self.conn.close()


@pytest.fixture
def naive_rig(make_rig: Callable[..., Rig]) -> Iterator[tuple[Rig, NaiveClient]]:
    """An emulated vehicle talked to by :class:`NaiveClient` (no dispatcher on the port)."""
    clock = rehearsal_clock()
    (port,) = free_udp_ports(1)
    fleet = start_fleet(1, clock=clock, gcs_ports=[port], spawns_enu_m=[ORIGIN])
    client = NaiveClient(port, clock)
    try:
        client.wait_heartbeat()
        # Wait for the estimator like anyone would.
        rig = Rig(fleet, None, port)  # type: ignore[arg-type]
        assert rig.until(lambda: rig.server.call(lambda m: m.lpos_valid(m.now_s)))
        yield Rig(fleet, None, port), client  # type: ignore[arg-type]
    finally:
        client.close()
        fleet.stop()
