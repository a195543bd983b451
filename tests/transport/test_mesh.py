"""The simulated mesh: range and loss windows decide delivery; bad bytes are dropped and counted."""

from __future__ import annotations

import logging

from missionctl.protocol import (
    COORDINATOR,
    PROTOCOL_VERSION,
    Announce,
    Finished,
    Message,
    Started,
)
from missionctl.spec.model import CommsNode, Vec3
from missionctl.transport import BROADCAST, SimulatedMesh


def _mesh(positions: dict[str, Vec3]) -> SimulatedMesh:
    return SimulatedMesh(
        positions,
        position_of=positions.__getitem__,
        nodes=[CommsNode(position_m=(0.0, 0.0, 0.0), range_m=10.0)],
        loss_windows_s={"b": [(5.0, 8.0)]},
    )


def test_range_and_loss_windows_decide_the_link() -> None:
    positions: dict[str, Vec3] = {"a": (1.0, 0.0, 0.0), "b": (2.0, 0.0, 0.0)}
    mesh = _mesh(positions)
    assert mesh.update(0.0) == []
    positions["a"] = (11.0, 0.0, 0.0)
    assert mesh.update(1.0) == [("a", False)]
    assert mesh.update(5.0) == [("b", False)]
    assert mesh.update(8.0) == [("b", True)]  # the window's end is exclusive
    mesh.silence("b")
    assert not mesh.endpoint("b").in_contact()
    assert mesh.update(9.0) == []  # a silenced agent stays down


def test_messages_cross_only_links_that_are_up_and_are_counted() -> None:
    positions: dict[str, Vec3] = {"a": (1.0, 0.0, 0.0), "b": (20.0, 0.0, 0.0)}
    mesh = _mesh(positions)
    mesh.update(0.0)
    heard: dict[str, list[Message]] = {"a": [], "b": []}
    for name in heard:
        mesh.endpoint(name).set_handler(heard[name].append)
    coordinator = mesh.endpoint(COORDINATOR)
    coordinator.send(Announce(round=1, tasks=()), BROADCAST)
    assert heard == {"a": [Announce(1, ())], "b": []}
    mesh.endpoint("a").send(Started("a", "T1", 0.0), COORDINATOR)
    mesh.endpoint("b").send(Finished("b", "T2", 0.0), COORDINATOR)  # out of range: lost
    assert coordinator.receive() == [Started("a", "T1", 0.0)]
    assert mesh.bytes_sent == sum(mesh.bytes_by_kind.values()) > 0
    assert set(mesh.bytes_by_kind) == {"announce", "started"}


def test_bytes_that_do_not_decode_are_logged_dropped_and_counted() -> None:
    mesh = _mesh({"a": (1.0, 0.0, 0.0)})
    coordinator = mesh.endpoint(COORDINATOR)
    records: list[logging.LogRecord] = []
    handler = logging.Handler()
    handler.emit = records.append  # type: ignore[method-assign]
    logger = logging.getLogger("missionctl.transport")
    logger.addHandler(handler)  # on the logger itself: whatever other tests did to propagation
    try:
        # [version, 99, "x"]: an unknown kind
        coordinator._deliver(bytes([0x93, PROTOCOL_VERSION, 0x63, 0xA1]) + b"x")
        coordinator._deliver(b"\xc1")
        assert coordinator.receive() == []  # a polling endpoint decodes here
    finally:
        logger.removeHandler(handler)
    assert coordinator.rejected == 2
    assert "unknown message kind 99" in records[0].getMessage()
