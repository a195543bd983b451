"""The link's threads: concurrent reads and writes on one pymavlink ``udpin`` connection, and
exceptions on the dispatcher's own threads surfacing as the vehicle's fault() (loopback only)."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from missionctl.emulator.fleet import free_udp_ports
from missionctl.mavlink import MavAutopilot, ScaledClock
from missionctl.mavlink.codec import common
from missionctl.vehicles.px4.link import Px4Link
from tests.vehicles.px4.rig import Rig

_CLIENTS = 300
"""New sender addresses, each a new element of pymavlink's set of udpin clients."""
_MIN_SENDS = 200
"""Sends per writer at least, all while the clients arrive (each goes to every client)."""
_LIMIT_S = 20.0


class _Sink:
    data = b""

    def write(self, buf: bytes) -> None:
        self.data = bytes(buf)


def _px4_heartbeat() -> bytes:
    mav = common().MAVLink(_Sink(), srcSystem=1, srcComponent=1)
    mav.send(mav.heartbeat_encode(2, MavAutopilot.PX4, 1, 0, 3))
    return bytes(mav.file.data)


@pytest.fixture
def thread_errors(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    """Exceptions that escaped any thread (they would be printed as a traceback)."""
    seen: list[str] = []
    monkeypatch.setattr(threading, "excepthook", lambda args: seen.append(repr(args.exc_value)))
    yield seen


def test_concurrent_reads_and_writes_on_one_udpin_connection(thread_errors: list[str]) -> None:
    # pymavlink's udpin adds each new sender address to a set in recv() while write() iterates
    # it: unserialized, a sender thread dies with "Set changed size during iteration" within
    # milliseconds here. New addresses keep arriving, as on a network with other traffic.
    (port,) = free_udp_ports(1)
    link = Px4Link(f"udpin:127.0.0.1:{port}", system_id=1, clock=ScaledClock())
    packet, stop, arrived = _px4_heartbeat(), threading.Event(), threading.Event()
    errors: list[str] = []
    sent = [0, 0]  # writer a, writer b

    def write(slot: int) -> None:
        deadline = time.monotonic() + _LIMIT_S
        while not (arrived.is_set() and sent[slot] >= _MIN_SENDS) and not errors:
            if time.monotonic() > deadline:
                return
            try:
                link.send("heartbeat", 6, 8, 0, 0, 4)
            except Exception as exc:
                errors.append(repr(exc))
            sent[slot] += 1

    def clients() -> None:
        for _ in range(_CLIENTS):
            if stop.is_set() or errors:
                break
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.sendto(packet, ("127.0.0.1", port))  # a fresh address each time
            time.sleep(0.001)  # spread the arrivals over the writers' sends
        arrived.set()

    threads = [threading.Thread(target=write, args=(i,)) for i in (0, 1)]
    threads.append(threading.Thread(target=clients))
    try:
        for t in threads:
            t.start()
        for t in threads:
            t.join(_LIMIT_S + 5.0)
        deadline = time.monotonic() + 5.0
        while link.state.heartbeat_s is None and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        stop.set()
        link.close()
    assert errors == []
    assert link.failure is None
    assert thread_errors == []
    assert min(sent) >= _MIN_SENDS
    assert link.state.heartbeat_s is not None  # the reader kept reading all along


def _wait(predicate: Callable[[], Any], limit_s: float = 10.0) -> Any:
    deadline = time.monotonic() + limit_s
    while not (value := predicate()) and time.monotonic() < deadline:
        time.sleep(0.01)
    return value


def test_a_failing_listener_is_the_vehicles_fault_and_the_reader_goes_on(
    make_rig: Callable[..., Rig], thread_errors: list[str]
) -> None:
    rig = make_rig()
    v = rig.vehicle

    def broken(msg: Any, now_s: float) -> None:
        if msg.get_type() == "LOCAL_POSITION_NED":
            raise ZeroDivisionError("a bug in a listener")

    v.link.add_listener(broken)
    fault = _wait(v.fault)
    assert fault == (
        "uav1 (system 1): dispatcher error: px4-read-1 (LOCAL_POSITION_NED): "
        "ZeroDivisionError('a bug in a listener')"
    )
    seen = v.link.state.positions_received
    assert _wait(lambda: v.link.state.positions_received > seen + 5)
    assert thread_errors == []


def test_a_failing_setpoint_thread_is_the_vehicles_fault_and_the_stream_goes_on(
    make_rig: Callable[..., Rig], thread_errors: list[str]
) -> None:
    rig = make_rig()
    v = rig.vehicle
    target, calls = v.streamer.target, [0]

    def flaky() -> Any:
        calls[0] += 1
        if calls[0] == 3:
            raise RuntimeError("once")
        return target()

    v.streamer.target = flaky  # type: ignore[method-assign]
    assert (
        _wait(v.fault) == "uav1 (system 1): dispatcher error: px4-setpoints-1: RuntimeError('once')"
    )
    sent = v.streamer.sent
    assert _wait(lambda: v.streamer.sent > sent + 5)  # PX4's proof of life never stops
    assert thread_errors == []


def test_a_failing_service_is_the_vehicles_fault_and_the_heartbeat_goes_on(
    make_rig: Callable[..., Rig], thread_errors: list[str]
) -> None:
    rig = make_rig()
    v = rig.vehicle
    v.link.add_service(lambda now_s: [][0])
    assert (
        _wait(v.fault)
        == "uav1 (system 1): dispatcher error: px4-gcs-1: IndexError('list index out of range')"
    )
    seen = rig.server.packets_in
    assert _wait(lambda: rig.server.packets_in > seen + 5)
    assert v.arm().name == "FAILURE"  # a vehicle with a fault is not flown on
    assert thread_errors == []


def test_a_rehearsal_on_ports_in_use_is_refused_before_its_emulators_send() -> None:
    # A second rehearsal on the example's ports must not spray its vehicles' telemetry (same
    # system ids) into the first: that is also a new udpin client address for the first.
    import dataclasses

    from missionctl.errors import DispatchError
    from missionctl.px4_session import px4_session
    from missionctl.spec import load_mission
    from tests.conftest import FIELD_DEMO

    holder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as pymavlink binds
    holder.bind(("127.0.0.1", 0))
    holder.setblocking(False)
    port = holder.getsockname()[1]
    mission = load_mission(FIELD_DEMO)
    first, *others = mission.agents
    mission = dataclasses.replace(
        mission, agents=(dataclasses.replace(first, link=f"udpin:127.0.0.1:{port}"), *others)
    )
    try:
        with (
            pytest.raises(DispatchError, match=f"UDP port {port} is already in use"),
            px4_session(mission, emulate=True, time_scale=5.0),
        ):
            pass
        time.sleep(0.2)
        with pytest.raises(BlockingIOError):
            holder.recv(2048)  # not a single datagram arrived
    finally:
        holder.close()
