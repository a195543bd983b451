"""Hostile MAVLink traffic against a flying link (issue 17, item 2): a forged signing timestamp,
a flood of datagrams from 20,000 source ports, and spoofed HEARTBEAT and LOCAL_POSITION_NED from
another address, signed and unsigned. None of them may fail the vehicle or feed its state."""

from __future__ import annotations

import socket
from collections.abc import Callable
from typing import Any

import pytest

from missionctl.mavlink import MavAutopilot, MavType
from missionctl.mavlink.codec import common
from missionctl.outcome import Outcome
from tests.vehicles.px4.rig import ORIGIN, Rig

KEY = bytes(range(32))
WRONG_KEY = bytes(32)
#: Timestamps are 10 µs since 2015 in 48 bits: this one is the largest there is.
TIMESTAMP_MAX = 2**48 - 2


class _Sink:
    data = b""

    def write(self, buf: bytes) -> None:
        self.data = bytes(buf)


def packet(
    src: tuple[int, int],
    encode: Callable[[Any], Any],
    *,
    key: bytes | None = None,
    link_id: int = 0,
    timestamp: int | None = None,
) -> bytes:
    """One MAVLink 2 packet from system/component ``src``, signed with ``key`` if given."""
    mav = common().MAVLink(_Sink(), srcSystem=src[0], srcComponent=src[1])
    if key is not None:
        mav.signing.secret_key = key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = link_id
        mav.signing.timestamp = timestamp if timestamp is not None else 1
    mav.send(encode(mav))
    return bytes(mav.file.data)


def heartbeat(mav: Any) -> Any:
    return mav.heartbeat_encode(MavType.QUADROTOR, MavAutopilot.PX4, 1, 0, 3)


def far_position(mav: Any) -> Any:
    # A jump of 100 km, with a boot clock that went back: a "reboot" and 116 km of flight.
    return mav.local_position_ned_encode(5, 100_000.0, 0.0, -2.0, 0.0, 0.0, 0.0)


def _heard(v: Any) -> int:
    with v.link.lock:
        return int(v.link.state.positions_received)


def _still_flying(rig: Rig, distance_before_m: float) -> None:
    v = rig.vehicle
    seen = _heard(v)
    rig.pass_time(4.0)  # longer than the link timeout: a cut link would be a fault by now
    assert v.fault() is None
    assert _heard(v) > seen + 30  # the vehicle's own positions kept coming
    assert v.distance_m - distance_before_m < 1.0
    target = (ORIGIN[0] + 1.0, ORIGIN[1], ORIGIN[2] + 1.0)
    assert rig.drive(lambda: v.goto(target)) is Outcome.SUCCESS


def test_a_forged_signing_timestamp_cuts_neither_side(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(signing_key=KEY)
    rig.fly_up(1.0)
    v, server = rig.vehicle, rig.server
    before = v.distance_m
    # To the dispatcher, from the vehicle's own address (as an on-path attacker can): a junk
    # signature on the vehicle's stream (link 0, system 1, component 1) at the last timestamp.
    forged = packet((1, 1), heartbeat, key=WRONG_KEY, timestamp=TIMESTAMP_MAX)
    server._sock.sendto(forged, server.gcs_address)
    # To the emulator: the same on the dispatcher's stream (system 255, component 190).
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(packet((255, 190), heartbeat, key=WRONG_KEY, timestamp=TIMESTAMP_MAX),
                 server.bound_address)  # fmt: skip
    _still_flying(rig, before)  # the goto in it needs the emulator to take our setpoints


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_spoofed_heartbeat_and_position_from_another_address(
    make_rig: Callable[..., Rig], signed: bool
) -> None:
    key = KEY if signed else None
    rig = make_rig(signing_key=key)
    rig.fly_up(1.0)
    v = rig.vehicle
    before = v.distance_m
    assert v.link.udp_peer is not None and v.link.udp_peer.peer is not None
    spoofs = [
        packet((1, 1), heartbeat, key=key, timestamp=TIMESTAMP_MAX),  # with the key, even
        packet((1, 1), far_position, key=key, timestamp=TIMESTAMP_MAX - 1),
        # A disarmed, "not PX4" heartbeat five times: what failed an agent before.
        *[packet((1, 1), lambda m: m.heartbeat_encode(2, 0, 0, 0, 3)) for _ in range(5)],
    ]
    url_port = int(v.link.url.rsplit(":", 1)[1])
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for data in spoofs:
            s.sendto(data, ("127.0.0.1", url_port))
        s.setblocking(False)
        _still_flying(rig, before)
        with pytest.raises(BlockingIOError):
            s.recv(2048)  # never answered
    assert v.link.udp_peer.dropped >= len(spoofs)
    with v.link.lock:
        assert not v.link.state.rebooted


def test_a_flood_from_20000_source_ports(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    rig.fly_up(1.0)
    v = rig.vehicle
    before = v.distance_m
    url_port = int(v.link.url.rsplit(":", 1)[1])
    listeners = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(20)]
    try:
        for s in listeners:
            s.sendto(b"\xfd", ("127.0.0.1", url_port))
            s.setblocking(False)
        for _ in range(20_000):
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.sendto(b"\xfd", ("127.0.0.1", url_port))  # a new source port each time
        _still_flying(rig, before)
        for s in listeners:
            with pytest.raises(BlockingIOError):
                s.recv(2048)  # none of them got a setpoint or a command
    finally:
        for s in listeners:
            s.close()
    assert v.link.udp_peer is not None and v.link.udp_peer.dropped > 1000
    assert v.link._conn.clients == {v.link.udp_peer.peer}  # one peer: a send is one sendto
