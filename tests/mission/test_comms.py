"""The communication model: mesh range, scripted loss windows, bytes of compact JSON."""

from __future__ import annotations

import dataclasses

import pytest

from missionctl.mission import Comms
from missionctl.mission.comms import message_bytes
from missionctl.report import MissionReport
from missionctl.spec import CommsNode, Mission
from tests.mission.conftest import RunFn


def test_range_and_windows() -> None:
    comms = Comms(
        [CommsNode((0.0, 0.0, 0.0), 10.0, "base"), CommsNode((30.0, 0.0, 0.0), 5.0)],
        {"uav1": [(10.0, 20.0)]},
    )
    assert comms.in_contact("uav1", (9.0, 0.0, 0.0), 5.0)
    assert not comms.in_contact("uav1", (9.0, 0.0, 0.0), 10.0)  # window start is inclusive
    assert comms.in_contact("uav1", (9.0, 0.0, 0.0), 20.0)  # window end is exclusive
    assert not comms.in_contact("uav2", (18.0, 0.0, 0.0), 0.0)  # between the two nodes
    assert comms.in_contact("uav2", (27.0, 0.0, 0.0), 0.0)
    assert Comms().in_contact("anyone", (1e6, 0.0, 0.0), 0.0)  # no nodes: covered everywhere


def test_bytes_are_compact_json() -> None:
    comms = Comms()
    msg = {"type": "bid", "bids": {"T1": 12.5}}
    assert message_bytes(msg) == len('{"bids":{"T1":12.5},"type":"bid"}')
    comms.send(msg)
    comms.send(msg)
    assert comms.bytes_exchanged == 2 * message_bytes(msg)


def test_report_counts_announce_bid_award_bytes(nominal: MissionReport) -> None:
    # Every round sends one announce and one award, and one bid per bidding agent.
    announces = [e for e in nominal.events if e.type == "announced"]
    assert len(announces) == nominal.rounds > 0
    assert 0 < nominal.bytes_exchanged / nominal.duration_s < 1000  # "a few hundred bytes/s"


def test_out_of_range_agent_drops_out_and_comes_back(
    field_mission: Mission, run_field: RunFn
) -> None:
    # One mesh node at the start area covering the west half of the mine only.
    mission = dataclasses.replace(
        field_mission, comms_nodes=(CommsNode((4.0, 30.0, 2.0), 45.0, "base"),)
    )
    report = run_field(mission)
    lost = [e for e in report.events if e.type == "comm_lost"]
    restored = [e for e in report.events if e.type == "comm_restored"]
    assert lost and len(restored) == len(lost)
    # T5 at x = 80 m is out of range: its agent finishes it out of contact and reports it later.
    t5 = next(t for t in report.tasks if t.id == "T5")
    assert t5.finished_s is not None
    finish = next(e for e in report.events if e.type == "finished" and e.task == "T5")
    assert finish.t_s >= t5.finished_s
    assert all(t.finished_s is not None or t.status == "assumed_done" for t in report.tasks)
    assert sum(1 for e in report.events if e.type == "finished") == len(
        {e.task for e in report.events if e.type == "finished"}
    )


@pytest.mark.parametrize("window", [(1.0, 2.0)])
def test_short_comm_loss_is_not_an_agent_loss(
    field_mission: Mission, run_field: RunFn, window: tuple[float, float]
) -> None:
    from missionctl.spec import Fault

    report = run_field(field_mission, faults=[Fault(agent="uav2", comm_loss_s=window)])
    assert not [e for e in report.events if e.type == "agent_lost"]
