"""The agent binds the library's primitives by name and fails early on one it does not provide."""

from __future__ import annotations

import dataclasses

import pytest

from missionctl.bt.primitives import UnboundPrimitive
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
    with pytest.raises(
        UnboundPrimitive,
        match=r"agent 'uav1', library 'other_quad': no action primitive 'fly_route' is bound",
    ):
        run_field(mission)
