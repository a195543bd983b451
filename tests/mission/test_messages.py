"""Coordinator and agents speak only in messages, encoded to bytes and decoded back.

The field demo flown through the simulated mesh, where every message crosses as the bytes of
``missionctl.protocol.encode``, gives the very report that missionctl wrote before the messages
existed (``reports/``, commit d2c7a7a), byte for byte apart from ``bytes_exchanged``.
"""

from __future__ import annotations

import ast
import dataclasses
import json
from pathlib import Path
from typing import Any

import pytest

from missionctl.dry_run import dry_run
from missionctl.mission.scripting import (
    parse_add_task,
    parse_cancel_task,
    parse_comm_loss,
    parse_fail,
)
from missionctl.protocol import decode
from missionctl.report import report_json
from missionctl.spec import Mission
from tests.conftest import ROOT
from tests.mission.conftest import RunFn

REPORTS = Path(__file__).parent / "reports"


def _comparable(doc: dict[str, Any]) -> dict[str, Any]:
    """The report without what changed on purpose since: the byte count (now of the encoded
    messages), in ``tasks[]`` the new ``status`` and ``execution_s`` (now the difference of
    the times as written, which can move it by 1 ms), the bids (since issue 16 one ``bids``
    summary per round instead of a ``bid`` event per agent, unless ``--log-bids``) and what an
    ``announced`` event lists (since issue 17's growth, the tasks new to the pool and a count,
    not the whole pool again)."""
    doc = dict(doc)
    doc.pop("bytes_exchanged")
    doc["events"] = [
        {**e, "data": {"round": e["data"]["round"]}} if e["type"] == "announced" else e
        for e in doc["events"]
        if e["type"] not in ("bid", "bids")
    ]
    doc["tasks"] = [
        {k: v for k, v in t.items() if k not in ("status", "execution_s")} for t in doc["tasks"]
    ]
    return doc


def _same_as_before(text: str, name: str) -> None:
    now, before = json.loads(text), json.loads((REPORTS / name).read_text())
    assert _comparable(now) == _comparable(before)
    assert now["bytes_exchanged"] > before["bytes_exchanged"] > 0
    for t in now["tasks"]:
        if t["finished_s"] is not None and t["assigned_s"] is not None:
            assert t["execution_s"] == round(t["finished_s"] - t["assigned_s"], 3)


def test_the_field_demo_gives_the_report_of_before_the_messages(
    field_mission: Mission, field_map: object, field_planner: object
) -> None:
    run = dry_run(field_mission, voxel_map=field_map, planner=field_planner)  # type: ignore[arg-type]
    decoded: list[str] = []
    coordinator_in = run.transport.endpoint("coordinator")
    deliver = coordinator_in._deliver

    def spy(data: bytes) -> None:  # every message the coordinator gets is bytes that decode
        decoded.append(type(decode(data)).__name__)
        deliver(data)

    coordinator_in._deliver = spy  # type: ignore[method-assign]
    report = run.run()
    _same_as_before(report_json(report), "field_demo.json")
    assert {"Bid", "Started", "Finished", "Heartbeat"} <= set(decoded)
    kinds = run.transport.bytes_by_kind
    assert set(kinds) == {"announce", "bid", "award", "started", "finished", "heartbeat"}
    assert sum(kinds.values()) == report.bytes_exchanged


def test_faults_and_operator_events_give_the_report_of_before(
    field_mission: Mission, run_field: RunFn
) -> None:
    adds = (parse_add_task("X1:30,30,2@40", field_mission),)
    report = run_field(
        field_mission,
        faults=[parse_fail("uav2@80", field_mission), parse_comm_loss("uav1@50-90", field_mission)],
        operator_events=[*adds, parse_cancel_task("T6@60", field_mission, adds)],
    )
    _same_as_before(report_json(report), "field_demo_faults.json")


def test_preemption_gives_the_report_of_before(field_mission: Mission, run_field: RunFn) -> None:
    auction = dataclasses.replace(field_mission.auction, preempt=True)
    report = run_field(dataclasses.replace(field_mission, auction=auction))
    _same_as_before(report_json(report), "field_demo_preempt.json")


@pytest.mark.parametrize("module", ["coordinator", "agent"])
def test_coordinator_and_agent_know_each_other_only_through_messages(module: str) -> None:
    path = ROOT / "missionctl" / "mission" / f"{module}.py"
    imported: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            imported.add(node.module)
        elif isinstance(node, ast.Import):
            imported.update(a.name for a in node.names)
    other = "agent" if module == "coordinator" else "coordinator"
    assert f"missionctl.mission.{other}" not in imported
    # The transport's interface only, never an implementation.
    assert not {
        m
        for m in imported
        if m.startswith("missionctl.transport.") and m != "missionctl.transport.base"
    }


def test_on_a_transport_that_is_not_synchronous_a_round_waits_for_its_bids(
    field_mission: Mission, field_map: object, field_planner: object
) -> None:
    # As over a network: the bids of a round are read at the coordinator's next step, so the
    # awards come a step (0.2 s) after the announce; the mission is still done in full.
    run = dry_run(field_mission, voxel_map=field_map, planner=field_planner)  # type: ignore[arg-type]
    run.coordinator.synchronous = False
    report = run.run()
    assert {t.status for t in report.tasks} == {"finished"}
    first = next(e for e in report.events if e.type == "announced")
    awarded = next(e for e in report.events if e.type == "awarded")
    assert (first.t_s, awarded.t_s) == (0.2, 0.2)  # announced at 0, closed with the bids at 0.2
    assert report.rounds > 0


def test_a_round_closes_without_an_agent_that_never_bids(
    field_mission: Mission, field_map: object, field_planner: object
) -> None:
    # uav3 hears nothing and answers nothing from 0 s (its radio is down): the round closes at
    # bid_timeout_s with the two others' bids, and uav3 gets nothing until it is back.
    from missionctl.spec import Fault

    run = dry_run(
        field_mission,
        voxel_map=field_map,
        planner=field_planner,  # type: ignore[arg-type]
        faults=[Fault(agent="uav3", comm_loss_s=(0.0, 3.0))],
    )
    run.coordinator.synchronous = False
    while run.now_s() < 2.0:
        run.step()
        run.advance()
    awarded = [e for e in run.log.since(0) if e.type == "awarded"]
    assert awarded and {e.agent for e in awarded} <= {"uav1", "uav2"}
    assert min(e.t_s for e in awarded) == pytest.approx(1.0)  # bid_timeout_s after 0 s
