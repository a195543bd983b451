"""The communication model: mesh range, scripted loss windows, bytes of the encoded messages."""

from __future__ import annotations

import dataclasses

import pytest

from missionctl.dry_run import dry_run
from missionctl.maps import VoxelMap
from missionctl.planning import Planner
from missionctl.spec import CommsNode, Mission
from missionctl.transport import SimulatedMesh
from tests.mission.conftest import RunFn


def test_range_and_windows() -> None:
    mesh = SimulatedMesh(
        ["uav1", "uav2"],
        position_of=lambda name: (0.0, 0.0, 0.0),
        nodes=[CommsNode((0.0, 0.0, 0.0), 10.0, "base"), CommsNode((30.0, 0.0, 0.0), 5.0)],
        loss_windows_s={"uav1": [(10.0, 20.0)]},
    )
    assert mesh.in_contact("uav1", (9.0, 0.0, 0.0), 5.0)
    assert not mesh.in_contact("uav1", (9.0, 0.0, 0.0), 10.0)  # window start is inclusive
    assert mesh.in_contact("uav1", (9.0, 0.0, 0.0), 20.0)  # window end is exclusive
    assert not mesh.in_contact("uav2", (18.0, 0.0, 0.0), 0.0)  # between the two nodes
    assert mesh.in_contact("uav2", (27.0, 0.0, 0.0), 0.0)
    free = SimulatedMesh(["anyone"], position_of=lambda name: (1e6, 0.0, 0.0))
    assert free.in_contact("anyone", (1e6, 0.0, 0.0), 0.0)  # no nodes: covered everywhere


def test_bytes_are_the_encoded_messages(
    field_mission: Mission, field_map: VoxelMap, field_planner: Planner
) -> None:
    run = dry_run(field_mission, voxel_map=field_map, planner=field_planner)
    report = run.run()
    kinds = run.transport.bytes_by_kind
    assert report.bytes_exchanged == sum(kinds.values())
    # The auction's own traffic is the reference system's "few hundred bytes per second"; the
    # heartbeats, one per agent per step with the whole agent state, are the most of the rest.
    auction = sum(v for k, v in kinds.items() if k != "heartbeat")
    assert 0 < auction / report.duration_s < 1000
    beats = kinds["heartbeat"] / report.duration_s / len(field_mission.agents)
    assert 0 < beats < 600  # bytes per second per agent, at 5 heartbeats per second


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


def test_an_agent_back_in_contact_mid_task_keeps_its_assumed_done_task(
    field_mission: Mission, run_field: RunFn
) -> None:
    # uav1 flies to T1 (finished near 38 s); its radio is down from 10 to 20 s, long enough to be
    # lost (heartbeat timeout 5 s) under assume_done, too short to finish T1 out of contact. The
    # first award after it comes back must not take T1 from it: comm loss never aborts a task.
    from missionctl.spec import Fault

    report = run_field(field_mission, faults=[Fault(agent="uav1", comm_loss_s=(10.0, 20.0))])
    types = [(e.type, e.task) for e in report.events if e.agent == "uav1"]
    assert ("assumed_done", "T1") in types and ("agent_recovered", None) in types
    assert ("preempted", "T1") not in types
    t1 = next(t for t in report.tasks if t.id == "T1")
    assert (t1.status, t1.agent) == ("finished", "uav1")
    assert {t.status for t in report.tasks} == {"finished"}
    finished = [e.task for e in report.events if e.type == "finished"]
    assert sorted(finished) == sorted(t.id for t in report.tasks)
