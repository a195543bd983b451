"""The agent binds the library's primitives by name and fails early on one it does not provide."""

from __future__ import annotations

import dataclasses

import pytest

from missionctl.bt.primitives import PrimitiveRegistry, UnboundPrimitive
from missionctl.errors import SpecError
from missionctl.mission.behaviour import check_bindings
from missionctl.outcome import Outcome
from missionctl.spec import Action, Mission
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
