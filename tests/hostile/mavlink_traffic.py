"""Hostile MAVLink traffic against a flying emulated PX4 and its dispatcher, under 2 GB.

``python -m tests.hostile.mavlink_traffic RESULTS.json`` sets ``RLIMIT_AS`` first, starts an
emulated vehicle (signed) with a dispatcher flying it, and a second, unsigned vehicle that
anybody may command, then runs each case of :data:`CASES`: a generator of one kind of hostile
traffic. Link attacks (forged signatures, spoofs, floods) go to the flown pair, from other
addresses and from the vehicle's own address where an on-path attacker could; malformed or
absurd messages (NaN and inf, garbage parameters and missions, 20,000 commands) go to the
unsigned vehicle, which must obey what is valid and survive the rest. After each case: both
emulator threads alive, their history bounded and their state finite; the dispatcher without a
fault, still hearing its vehicle and still flying a goto. Results go to JSON for
``test_mavlink_traffic.py``.
"""

from __future__ import annotations

import json
import math
import resource
import socket
import struct
import sys
import time
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np

MEMORY_LIMIT_BYTES = 2 * 2**30
KEY = bytes(range(32))
SEED = 17


class _Sink:
    data = b""

    def write(self, buf: bytes) -> None:
        self.data = bytes(buf)


class Target:
    """The vehicle under attack, its dispatcher, and sockets to attack them from."""

    def __init__(self) -> None:
        from missionctl.emulator import free_udp_ports, start_fleet
        from missionctl.mavlink import REHEARSAL_MAX_STEP_S, ScaledClock
        from missionctl.vehicles.px4 import Px4Vehicle

        self.clock = ScaledClock(5.0, max_step_s=REHEARSAL_MAX_STEP_S)
        (port,) = free_udp_ports(1)
        self.fleet = start_fleet(
            1, clock=self.clock, gcs_ports=[port], signing_key=KEY, on_error=lambda text: None
        )
        self.server = self.fleet.vehicle(0)
        (sink,) = free_udp_ports(1)  # the unsigned vehicle sends to nobody
        self.loose_fleet = start_fleet(
            1, clock=self.clock, gcs_ports=[sink], on_error=lambda text: None
        )
        self.loose = self.loose_fleet.vehicle(0)
        self.loose_address = self.loose.bound_address
        self.vehicle = Px4Vehicle(
            "uav1", url=f"udpin:127.0.0.1:{port}", system_id=1, origin_enu_m=(0.0, 0.0, 0.0),
            clock=self.clock, speed_mps=2.0, signing_key=KEY,
        )  # fmt: skip
        self.vehicle.wait_ready(20.0)
        self.dispatcher_address = ("127.0.0.1", port)
        self.emulator_address = self.server.bound_address
        self.attacker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.rng = np.random.default_rng(SEED)
        self._fly_up()

    def drive(self, fn: Callable[[], Any], limit_s: float = 30.0) -> Any:
        from missionctl.outcome import Outcome

        t0 = self.clock.now_s()
        while (outcome := fn()) is Outcome.RUNNING and self.clock.now_s() - t0 < limit_s:
            self.clock.sleep(0.1)
        return outcome

    def _fly_up(self) -> None:
        from missionctl.outcome import Outcome

        v = self.vehicle
        for step in (v.set_home, v.arm, v.set_offboard, lambda: v.takeoff(1.5)):
            assert self.drive(step) is Outcome.SUCCESS, v.last_note("arm")

    def to_both(self, data: bytes) -> None:
        for address in (self.dispatcher_address, self.emulator_address, self.loose_address):
            self.attacker.sendto(data, address)

    def from_vehicle(self, data: bytes) -> None:
        """Send as the vehicle's own address does (an on-path attacker, or a spoofer)."""
        self.server._sock.sendto(data, self.server.gcs_address)

    def check(self, case: str, goal_x: float) -> str | None:
        """What is wrong after ``case``, or None."""
        from missionctl.outcome import Outcome

        v = self.vehicle
        with v.link.lock:
            heard = v.link.state.positions_received
        sent = self.loose.packets_out
        t0 = self.clock.now_s()
        while self.clock.now_s() - t0 < 4.0:  # longer than the link timeout
            self.clock.sleep(0.1)
        for s in (self.server, self.loose):
            if s.error is not None:
                return f"an emulator stopped: {s.error}"
            if len(s.errors) > 100 or len(s.commands_seen) > 1000:
                return f"unbounded history: {len(s.errors)} errors, {len(s.commands_seen)} commands"
            if not all(math.isfinite(x) for x in s.call(lambda m: (*m.pos, *m.vel))):
                return "an emulated vehicle's state is not finite"
        if self.loose.packets_out < sent + 10:
            return "the unsigned vehicle fell silent"
        if (fault := v.fault()) is not None:
            return f"the dispatcher faulted: {fault}"
        with v.link.lock:
            if v.link.state.positions_received < heard + 30:
                return "the dispatcher stopped hearing the vehicle"
        if self.drive(lambda: v.goto((goal_x, 0.0, 1.5))) is not Outcome.SUCCESS:
            return f"a goto failed: {v.last_note('goto')}"
        return None

    def close(self) -> None:
        self.attacker.close()
        self.vehicle.close()
        self.fleet.stop()
        self.loose_fleet.stop()


def _mav(src: tuple[int, int], key: bytes | None = None, timestamp: int = 1) -> Any:
    from missionctl.mavlink.codec import common

    mav = common().MAVLink(_Sink(), srcSystem=src[0], srcComponent=src[1])
    if key is not None:
        mav.signing.secret_key, mav.signing.sign_outgoing = key, True
        mav.signing.link_id, mav.signing.timestamp = 0, timestamp
    return mav


def _pack(mav: Any, msg: Any) -> bytes:
    mav.send(msg)
    return bytes(mav.file.data)


def random_datagrams(t: Target) -> None:
    for _ in range(10_000):
        t.to_both(t.rng.bytes(int(t.rng.integers(1, 300))))


def malformed_frames(t: Target) -> None:
    good = _pack(_mav((255, 190), KEY), _mav((255, 190)).heartbeat_encode(6, 8, 0, 0, 4))
    for i in range(2_000):
        frame = bytearray(good)
        frame[int(t.rng.integers(1, len(frame)))] ^= int(t.rng.integers(1, 256))
        t.to_both(bytes(frame[: int(t.rng.integers(1, len(frame) + 1))] if i % 3 else frame))
    t.to_both(b"\xfd" + b"\xff" * 300)  # a header that promises more than there is


def nan_commands(t: Target) -> None:
    from missionctl.mavlink import MavCmd

    mav = _mav((255, 190))
    values = (math.nan, math.inf, -math.inf, 3.4e38, -3.4e38)  # float32 holds no more
    for command in MavCmd:
        if command is MavCmd.PREFLIGHT_REBOOT_SHUTDOWN:
            continue
        for v in values:
            t.attacker.sendto(
                _pack(mav, mav.command_long_encode(1, 1, command, 0, *[v] * 7)),
                t.loose_address,
            )
            t.attacker.sendto(
                _pack(mav, mav.command_int_encode(1, 1, 0, command, 0, 0, v, v, v, v, 0, 0, v)),
                t.loose_address,
            )


def nan_setpoints(t: Target) -> None:
    mav = _mav((255, 190))
    for frame in (1, 7, 8, 9):
        for mask in (0, 2552, 3576, 0xFFFF):
            for v in (math.nan, math.inf):
                msg = mav.set_position_target_local_ned_encode(
                    0, 1, 1, frame, mask, v, v, v, v, v, v, v, v, v, v, v
                )
                t.attacker.sendto(_pack(mav, msg), t.loose_address)


def parameter_garbage(t: Target) -> None:
    mav = _mav((255, 190))
    names = [b"", b"\xff\xfe\x00bad", b"COM_OBL_RC_ACT", b"NOT_A_PARAM", b"A" * 16]
    for name in names:
        for value, kind in ((math.nan, 9), (math.inf, 6), (1e30, 9), (-1.0, 200), (3.0, 0)):
            t.attacker.sendto(_pack(mav, mav.param_set_encode(1, 1, name, value, kind)),
                              t.loose_address)  # fmt: skip
        for index in (-1, 0, 10_000, 32_767):
            t.attacker.sendto(
                _pack(mav, mav.param_request_read_encode(1, 1, name, index)), t.loose_address
            )
    t.attacker.sendto(_pack(mav, mav.param_request_list_encode(1, 1)), t.loose_address)


def mission_garbage(t: Target) -> None:
    mav = _mav((255, 190))
    for count in (0, 1, 65_535):
        for kind in (0, 1, 2, 255, 7):
            t.attacker.sendto(_pack(mav, mav.mission_count_encode(1, 1, count, kind)),
                              t.loose_address)  # fmt: skip
            t.attacker.sendto(_pack(mav, mav.mission_request_list_encode(1, 1, kind)),
                              t.loose_address)  # fmt: skip


def command_flood(t: Target) -> None:
    mav = _mav((255, 190))
    packet_of = [_pack(mav, mav.command_long_encode(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0))
                 for _ in range(2_000)]  # fmt: skip
    for i in range(20_000):
        t.attacker.sendto(packet_of[i % len(packet_of)], t.loose_address)


def forged_signatures(t: Target) -> None:
    heartbeat = _mav((1, 1)).heartbeat_encode(2, 12, 1, 0, 3)
    for timestamp in (2**48 - 2, 2**47, 1):
        t.from_vehicle(_pack(_mav((1, 1), bytes(32), timestamp), heartbeat))
        forged = _mav((255, 190), bytes(32), timestamp)
        t.attacker.sendto(_pack(forged, forged.heartbeat_encode(6, 8, 0, 0, 4)),
                          t.emulator_address)  # fmt: skip


def unsigned_spoofs(t: Target) -> None:
    mav = _mav((1, 1))
    for msg in (
        mav.heartbeat_encode(2, 12, 0, 0, 3),  # disarmed
        mav.local_position_ned_encode(1, 100_000.0, 0, 0, 0, 0, 0),  # far, and "rebooted"
        mav.command_long_encode(1, 1, 400, 0, 0, 21196, 0, 0, 0, 0, 0),  # force disarm
    ):
        data = _pack(mav, msg)
        t.from_vehicle(data)  # to the dispatcher: unsigned, so never heard
        t.attacker.sendto(data, t.emulator_address)  # to the vehicle: unsigned, ignored


def port_flood(t: Target) -> None:
    for _ in range(20_000):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(struct.pack("B", 0xFD), t.dispatcher_address)


CASES: dict[str, Callable[[Target], None]] = {
    f.__name__: f
    for f in (
        random_datagrams,
        malformed_frames,
        nan_commands,
        nan_setpoints,
        parameter_garbage,
        mission_garbage,
        command_flood,
        forged_signatures,
        unsigned_spoofs,
        port_flood,
    )
}


def main() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
    results: dict[str, Any] = {}
    target = Target()
    try:
        for i, (name, case) in enumerate(CASES.items()):
            start = time.monotonic()
            try:
                case(target)
                problem = target.check(name, goal_x=2.0 if i % 2 else 0.0)
            except BaseException:
                problem = traceback.format_exc(limit=8)
            results[name] = {"problem": problem, "seconds": time.monotonic() - start}
    finally:
        target.close()
    results["_limits"] = {"rlimit_as": list(resource.getrlimit(resource.RLIMIT_AS))}
    with open(sys.argv[1], "w", encoding="utf-8") as handle:
        json.dump(results, handle)


if __name__ == "__main__":
    main()
