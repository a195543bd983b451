"""The canonical documents in the repository are valid, and load into the typed model."""

from __future__ import annotations

import json

from missionctl.spec import load_library, load_mission
from tests.conftest import EXAMPLES, FIELD_DEMO, LIBRARIES, REFERENCE_LIBRARY, ROOT
from tests.spec.helpers import validate


def test_examples_and_libraries_validate() -> None:
    code, out = validate(EXAMPLES, LIBRARIES, check_map=True)
    assert (code, out) == (0, "")


def test_reference_library_loads() -> None:
    lib = load_library(REFERENCE_LIBRARY)
    names = [a.name for a in lib.actions]
    assert names[:6] == [
        "Set home location",
        "Arm",
        "Set flight mode OFFBOARD",
        "Takeoff",
        "Update path",
        "Follow path",
    ]
    assert "Land" in names
    takeoff = lib.actions[3]
    assert takeoff.pre == ("Has home location", "Is armed", "In OFFBOARD mode")
    assert takeoff.post == ("Is flying",)
    assert takeoff.cost == 1.0
    assert lib.actions[2].primitive == "set_flight_mode_offboard"
    assert lib.goal_for_task_type("inspect") == ("At goal point",)
    assert lib.default_goal == ("At home", "Is landed")


def test_field_demo_loads() -> None:
    mission = load_mission(FIELD_DEMO)
    assert [a.name for a in mission.agents] == ["uav1", "uav2", "uav3"]
    assert len(mission.tasks) == 7
    assert mission.task("T7").added_at_s == 116
    assert mission.auction.rate_hz == 0.2
    assert mission.agents[0].library.name == "px4_quadrotor"


def test_every_example_names_its_schema() -> None:
    for path in sorted(EXAMPLES.rglob("*.yaml")) + sorted(LIBRARIES.rglob("*.yaml")):
        first = path.read_text(encoding="utf-8").splitlines()[0]
        assert first.startswith("# yaml-language-server: $schema="), path
        target = (path.parent / first.split("=", 1)[1]).resolve()
        assert target.is_file(), path
        assert json.loads(target.read_text())["$schema"].endswith("2020-12/schema")


def test_schemas_are_draft_2020_12_and_closed() -> None:
    from jsonschema import Draft202012Validator

    for path in sorted((ROOT / "schemas").glob("*.schema.json")):
        schema = json.loads(path.read_text())
        Draft202012Validator.check_schema(schema)
        assert schema["additionalProperties"] is False, path


def test_every_example_link_listens_on_loopback_only() -> None:
    # Issue 17: the examples listened on udpin:0.0.0.0, where anybody on the site's network
    # could fail an agent with five spoofed heartbeats (docs/px4.md says how to bind a radio).

    missions = [p for p in sorted(EXAMPLES.rglob("*.yaml")) if "kind: Mission" in p.read_text()]
    links = [a.link for p in missions for a in load_mission(p).agents if a.link is not None]
    assert len(links) >= 3
    assert all(link.split(":")[1] == "127.0.0.1" for link in links), links
