"""The agent binds the library's primitives by name and fails early on one it does not provide;
it never flies a task it has finished again."""

from __future__ import annotations

import dataclasses

import pytest

from missionctl.bt.primitives import PrimitiveRegistry, UnboundPrimitive
from missionctl.dry_run import sim_fleet
from missionctl.errors import SpecError
from missionctl.maps import VoxelMap
from missionctl.mission.agent import MissionAgent
from missionctl.mission.behaviour import check_bindings
from missionctl.mission.events import EventLog
from missionctl.outcome import Outcome
from missionctl.planning import Planner
from missionctl.protocol import Award, TaskInfo
from missionctl.spec import Action, Mission
from missionctl.transport.mesh import SimulatedMesh
from tests.mission.conftest import RunFn


def test_a_library_with_other_primitive_names_is_refused(
    field_mission: Mission, run_field: RunFn
) -> None:
    reference = field_mission.agents[0].library
    renamed = dataclasses.replace(
        reference,
        name="other_quad",
        actions=tuple(
            Action(a.name, a.pre, a.post, a.cost, primitive="fly_route")
            if a.name == "Follow path"
            else a
            for a in reference.actions
        ),
    )
    agents = (dataclasses.replace(field_mission.agents[0], library=renamed),)
    mission = dataclasses.replace(field_mission, agents=agents + field_mission.agents[1:])
    # Before any agent is built, at the action's line in the library the mission names.
    with pytest.raises(SpecError) as info:
        run_field(mission)
    assert str(info.value) == (
        f"{reference.source}:24:11: actions[5].name: action 'Follow path' runs the primitive "
        "'fly_route', which neither the dry run nor PX4 provides (they provide "
        "set_home_location, arm, set_flight_mode_offboard, takeoff, update_path, follow_path, "
        "return_home, land)"
    )


def test_an_agent_still_refuses_a_primitive_its_registry_lacks(field_mission: Mission) -> None:
    # The guard behind the check above, for an agent built outside a MissionRun.
    library = field_mission.agents[0].library
    registry = PrimitiveRegistry()
    registry.register_action("set_home_location", lambda: Outcome.SUCCESS)
    with pytest.raises(UnboundPrimitive) as info:
        check_bindings(library, registry, agent="uav1")
    assert str(info.value) == (
        "agent 'uav1', library 'px4_quadrotor': no condition primitive 'has_home_location' is bound"
    )


def test_an_award_that_crossed_the_agents_finish_report_does_not_send_it_back(
    field_mission: Mission, field_map: VoxelMap, field_planner: Planner
) -> None:
    # On a network the coordinator can award a queue that still holds the task the agent has
    # just finished (its Finished and the award cross): the agent must not fly it again.
    spec = field_mission.agents[0]
    vehicle = sim_fleet(dataclasses.replace(field_mission, agents=(spec,)), field_map)[spec.name]
    mesh = SimulatedMesh([spec.name], position_of=lambda _: vehicle.position())
    events = EventLog()
    agent = MissionAgent(
        spec,
        vehicle,
        field_planner,
        mesh.endpoint(spec.name),
        idle_timeout_s=field_mission.default_behaviour.idle_timeout_s,
        is_free=lambda p: True,
        log=events.append,
    )
    x, y, _ = spec.start_m
    near = TaskInfo("N1", (x + 2.0, y, 2.0), dwell_s=1.0)
    agent.handle(Award(spec.name, seq=1, round=1, queue=(near,)))
    now = 0.0
    while not agent.finished and now < 60:
        now += 0.2
        vehicle.advance(0.2)
        agent.step(now)
    assert [tid for tid, _ in agent.finished] == ["N1"]
    agent.handle(Award(spec.name, seq=2, round=2, queue=(near,)))
    for _ in range(10):
        now += 0.2
        vehicle.advance(0.2)
        agent.step(now)
    assert agent.task is None and agent.queue == []
    assert [e.task for e in events.of_type("started")] == ["N1"]
    assert agent.last_seq == 2  # the award was applied, its finished task left out
