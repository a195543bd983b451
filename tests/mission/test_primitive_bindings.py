"""A library primitive that no agent provides is refused at the library's line by ``validate``,
``plan`` and ``run`` (dry run and PX4), before anything flies; it failed when the first agent
was built, naming neither the file nor the line."""

from __future__ import annotations

from pathlib import Path

import pytest

from missionctl.dry_run import dry_run
from missionctl.errors import SpecError
from missionctl.maps import VoxelMap
from missionctl.mission.primitives import ACTION_PRIMITIVES, CONDITION_PRIMITIVES
from missionctl.planning import Planner
from missionctl.spec import Mission, load_mission
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY, CliRun
from tests.spec.helpers import validate

LIBRARY = REFERENCE_LIBRARY.read_text()
#: (the changes to the reference library, what validate says, at which line and column)
CASES = {
    "action_primitive": (
        (("  - name: Arm\n", "  - name: Arm\n    primitive: arm_motors\n"),),
        "16:16: actions[1].primitive: action 'Arm' runs the primitive 'arm_motors', which "
        "neither the dry run nor PX4 provides (they provide set_home_location, arm, "
        "set_flight_mode_offboard, takeoff, update_path, follow_path, return_home, land)",
    ),
    "action_name": (
        (("  - name: Follow path\n", "  - name: Fly along path\n"),),
        "24:11: actions[5].name: action 'Fly along path' runs the primitive 'fly_along_path', "
        "which neither the dry run nor PX4 provides (did you mean 'follow_path'?)",
    ),
    "condition_in_pre": (
        (
            ("pre: [Is flying, Has path]", "pre: [Is flying, Has path, Roof checked]"),
            ("conditions:\n", "conditions:\n  - name: Roof checked\n"),
        ),
        "26:32: actions[5].pre[2]: condition 'Roof checked' of action 'Follow path' is sensed by "
        "the primitive 'roof_checked', which neither the dry run nor PX4 provides (they provide "
        "has_home_location, is_armed, in_offboard_mode, is_flying, has_path, at_goal_point, "
        "at_home, is_landed, has_task, idle_timeout_elapsed)",
    ),
    "declared_condition": (
        (("  - name: Is flying\n", "  - name: Is flying\n    primitive: is_airborne\n"),),
        "11:16: conditions[0].primitive: condition 'Is flying' of action 'Takeoff' is sensed by "
        "the primitive 'is_airborne', which neither the dry run nor PX4 provides (did you mean "
        "'is_armed'?)",
    ),
}


def _mission(folder: Path, case: str) -> tuple[Path, Path]:
    text = LIBRARY
    for old, new in CASES[case][0]:
        assert old in text, old
        text = text.replace(old, new, 1)
    library = folder / "lib.yaml"
    library.write_text(text)
    mission = folder / "m.yaml"
    mission.write_text(
        FIELD_DEMO.read_text().replace("../../capability_libraries/px4_quadrotor.yaml", "lib.yaml")
    )
    return library, mission


def test_the_catalogue_is_what_every_agent_binds(
    field_mission: Mission, field_map: VoxelMap, field_planner: Planner
) -> None:
    run = dry_run(field_mission, voxel_map=field_map, planner=field_planner)
    for agent in run.agents.values():
        assert set(agent.registry.actions) == set(ACTION_PRIMITIVES)
        assert set(agent.registry.conditions) == set(CONDITION_PRIMITIVES)


@pytest.mark.parametrize("case", sorted(CASES))
def test_validate_names_the_action_at_its_library_line(tmp_path: Path, case: str) -> None:
    library, mission = _mission(tmp_path, case)
    expected = f"{library}:{CASES[case][1]}\n"
    assert validate(library) == (1, expected)
    assert validate(mission) == (1, expected)  # once, in the library, not in the mission


@pytest.mark.parametrize(
    "argv",
    [("plan",), ("run",), ("run", "--px4", "--emulate", "--time-scale", "10")],
    ids=["plan", "run", "run-px4"],
)
def test_plan_and_run_refuse_it_before_anything_flies(
    tmp_path: Path, cli: CliRun, argv: tuple[str, ...]
) -> None:
    library, mission = _mission(tmp_path, "action_primitive")
    report = tmp_path / "r.json"
    extra = ("--report", str(report)) if argv[0] == "run" else ()
    code, out, err = cli(argv[0], str(mission), *argv[1:], *extra)
    assert (code, out) == (1, "")
    assert err == f"error: {library.resolve()}:{CASES['action_primitive'][1]}\n"
    assert not report.exists()


def test_a_mission_built_in_code_is_refused_by_the_dry_run(tmp_path: Path) -> None:
    _, mission = _mission(tmp_path, "condition_in_pre")
    with pytest.raises(SpecError, match=r"lib.yaml:26:32: actions\[5\].pre\[2\]: condition 'Roof"):
        dry_run(load_mission(mission))
