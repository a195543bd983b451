"""A mission's agents' ``system_id`` and ``mavlink.signing_key_env`` reach the dispatcher."""

from __future__ import annotations

import dataclasses

import pytest

from missionctl.emulator.fleet import free_udp_ports, start_for_mission
from missionctl.emulator.params import MINE_PARAMS
from missionctl.mavlink import signing_key_from_env, signing_key_from_text
from missionctl.spec import Mission, load_mission
from missionctl.vehicles.px4 import connect_fleet
from tests.conftest import FIELD_DEMO


def _mission_with_ids() -> Mission:
    mission = load_mission(FIELD_DEMO)
    ports = free_udp_ports(len(mission.agents))
    agents = tuple(
        dataclasses.replace(a, link=f"udpin:127.0.0.1:{port}", system_id=sysid)
        for a, port, sysid in zip(mission.agents, ports, (7, None, 9), strict=True)
    )
    return dataclasses.replace(mission, agents=agents)


def test_system_ids_come_from_the_mission(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MISSIONCTL_MAVLINK_KEY", raising=False)
    mission = _mission_with_ids()
    with start_for_mission(mission, params=MINE_PARAMS) as emulators:
        assert [s.system_id for s in emulators.servers] == [7, 2, 9]
        fleet = connect_fleet(mission, wait_ready=True, ready_timeout_s=20)
        with fleet:
            assert {name: v.system_id for name, v in fleet.items()} == {
                "uav1": 7,
                "uav2": 2,
                "uav3": 9,
            }


def test_signing_key_comes_from_the_variable_the_mission_names(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("TEST_MISSION_KEY", "correct horse battery staple")
    assert signing_key_from_env("TEST_MISSION_KEY") == signing_key_from_text(
        "correct horse battery staple"
    )
    monkeypatch.delenv("TEST_MISSION_KEY")
    assert signing_key_from_env("TEST_MISSION_KEY") is None
