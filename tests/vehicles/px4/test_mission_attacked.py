"""A signed PX4 mission flown through hostile traffic (issue 17, item 2): forged signing
timestamps from every vehicle's address, a flood from thousands of source ports, and spoofed
HEARTBEAT and LOCAL_POSITION_NED from another address, all during the flight. No agent fails,
every task is done, and the report says what the same mission's report says unattacked."""

from __future__ import annotations

import dataclasses
import json
import socket
import threading
from typing import Any

import pytest

from missionctl.dry_run import run_mission
from missionctl.maps import load_map
from missionctl.px4_session import px4_session
from missionctl.report import report_json
from missionctl.spec import load_mission
from tests.conftest import FIELD_DEMO
from tests.vehicles.px4.rig import MISSION_TIME_SCALE
from tests.vehicles.px4.test_hostile_link import (
    KEY,
    TIMESTAMP_MAX,
    WRONG_KEY,
    far_position,
    heartbeat,
    packet,
)


def _attack(session: Any, stop: threading.Event) -> None:
    servers = session.emulators.servers
    ports = [int(v.link.url.rsplit(":", 1)[1]) for v in session.vehicles.values()]
    spoofer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        while not stop.wait(0.05):
            for server, port in zip(servers, ports, strict=True):
                sysid = server.system_id
                forged = packet((sysid, 1), heartbeat, key=WRONG_KEY, timestamp=TIMESTAMP_MAX)
                server._sock.sendto(forged, server.gcs_address)  # from the vehicle's address
                for spoof in (
                    packet((sysid, 1), far_position),
                    packet((sysid, 1), heartbeat),
                    packet((sysid, 1), far_position, key=WRONG_KEY, timestamp=TIMESTAMP_MAX),
                ):
                    spoofer.sendto(spoof, ("127.0.0.1", port))
                for _ in range(50):  # new source ports all the time
                    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                        s.sendto(b"\xfd", ("127.0.0.1", port))
    finally:
        spoofer.close()


def _fly(attacked: bool) -> tuple[dict[str, Any], list[int], list[object]]:
    """The one-task signed mission over emulated PX4s, attacked or not: its report, the packets
    each link dropped and each vehicle's fault."""
    mission = load_mission(FIELD_DEMO)
    # One task keeps it short; all three links are attacked, the idle vehicles' too.
    mission = dataclasses.replace(mission, tasks=tuple(t for t in mission.tasks if t.id == "T1"))
    mission = dataclasses.replace(mission, require_signing=True)
    grid = load_map(mission.map, FIELD_DEMO.parent)
    stop = threading.Event()
    with px4_session(
        mission, emulate=True, voxel_map=grid, time_scale=MISSION_TIME_SCALE, free_ports=True
    ) as session:
        attacker = threading.Thread(target=_attack, args=(session, stop), daemon=True)
        if attacked:
            attacker.start()
        try:
            report = run_mission(
                session.mission, vehicles=session.vehicles, clock=session.clock,
                voxel_map=grid, max_duration_s=600.0,
            )  # fmt: skip
        finally:
            stop.set()
            if attacked:
                attacker.join(10.0)
        dropped = [v.link.udp_peer.dropped for v in session.vehicles.values() if v.link.udp_peer]
        faults = [v.fault() for v in session.vehicles.values()]
    return json.loads(report_json(report)), dropped, faults


def _outcome(doc: dict[str, Any]) -> dict[str, Any]:
    """What a report says happened, without the timings a flight over MAVLink varies in."""
    kinds = ("awarded", "finished", "agent_failed", "agent_lost", "rebooted", "landed")
    return {
        "events": sorted(
            {
                (e["type"], e.get("agent"), e.get("task"))
                for e in doc["events"]
                if e["type"] in kinds
            },
            key=str,
        ),
        "tasks": [(t["id"], t["finished_s"] is not None) for t in doc["tasks"]],
    }


def test_an_attacked_signed_mission_is_flown_as_if_nothing_happened(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("MISSIONCTL_MAVLINK_KEY", KEY.hex())
    quiet, _, _ = _fly(attacked=False)
    doc, dropped, faults = _fly(attacked=True)
    assert faults == [None, None, None]
    assert [e for e in doc["events"] if e["type"] in ("agent_failed", "agent_lost")] == []
    assert all(t["finished_s"] is not None for t in doc["tasks"])
    assert len(dropped) == 3 and min(dropped) > 100
    # The report is the one the same mission gives unattacked: the same awards, finishes and
    # landings by the same agents, and distances as flown (no 100 km spoofed jumps).
    assert _outcome(doc) == _outcome(quiet)
    for agent, reference in zip(doc["agents"], quiet["agents"], strict=True):
        assert agent["name"] == reference["name"]
        assert agent["distance_m"] == pytest.approx(reference["distance_m"], rel=0.1, abs=2.0)
