"""Every class of bad document gives exit code 1 and an exact ``FILE:LINE:COLUMN: message``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.spec.helpers import LIB, MISSION, validate, write

# (document text, expected "LINE:COLUMN: message" lines)
CASES: dict[str, tuple[str | bytes, list[str]]] = {
    "malformed_yaml": (
        "kind: Mission\nname: [a\n",
        ["3:1: invalid YAML: expected ',' or ']', but got '<stream end>'"],
    ),
    "bad_indent": (
        "kind: Mission\n  name: x\n",
        ["2:7: invalid YAML: mapping values are not allowed here"],
    ),
    "empty": ("", ["1:1: empty document; expected a mapping with a 'kind' field"]),
    "only_comments": (
        "# nothing\n",
        ["1:1: empty document; expected a mapping with a 'kind' field"],
    ),
    "top_level_list": (
        "- a\n- b\n",
        ["1:1: top level must be a mapping with a 'kind' field, not a list"],
    ),
    "top_level_scalar": (
        "hello\n",
        ["1:1: top level must be a mapping with a 'kind' field, not a string"],
    ),
    "missing_kind": (
        "name: x\n",
        ["1:1: missing 'kind'; expected one of CapabilityLibrary, Mission"],
    ),
    "unknown_kind": (
        "kind: Misson\nname: x\n",
        [
            "1:7: unknown kind 'Misson' (did you mean 'Mission'?); expected one of CapabilityLibrary, Mission"
        ],
    ),
    "binary": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ["1:1: not a text file (binary content)"]),
    "not_utf8": (b"kind: Mission\nname: \xff\xfe\n", ["2:1: not a text file (not valid UTF-8)"]),
    "control_character": (
        "kind: Mission\nname: a\x01b\n",
        ["2:1: not a text file (control character #x0001)"],
    ),
    "deeply_nested": (
        "a: " + "[" * 5000 + "]" * 5000 + "\n",
        ["1:67: invalid YAML: nested deeper than 64 levels"],
    ),
    "self_alias": (
        "kind: Mission\nself: &s [1, *s]\n",
        [
            "2:14: alias '*s' is inside the value of its own anchor '&s' (line 2), which would "
            "repeat forever"
        ],
    ),
    "alias_bomb": (
        "kind: Mission\na: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n"
        + "".join(
            f"{c}: &{c} [{', '.join([f'*{p}'] * 10)}]\n"
            for p, c in zip("abcde", "bcdef", strict=True)
        ),
        ["7:36: document too large: more than 1,000,000 values with its aliases expanded"],
    ),
    "duplicate_key": (
        "kind: Mission\nname: a\nname: b\n",
        ["3:1: duplicate key 'name' (first defined at line 2)"],
    ),
    "unknown_field": (
        MISSION.replace("    speed_mps: 1\n", "    speed_mps: 1\n    sped_mps: 2\n"),
        ["10:5: agents[0]: unknown field 'sped_mps' (did you mean 'speed_mps'?)"],
    ),
    "missing_field": (
        MISSION.replace("    speed_mps: 1\n", ""),
        ["6:5: agents[0]: missing required field 'speed_mps'"],
    ),
    "wrong_type": (
        MISSION.replace("speed_mps: 1", "speed_mps: fast"),
        ["9:16: agents[0].speed_mps: expected a number, got string 'fast'"],
    ),
    "zero_speed": (
        MISSION.replace("speed_mps: 1", "speed_mps: 0"),
        ["9:16: agents[0].speed_mps: must be greater than 0, got 0"],
    ),
    "negative_dwell": (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3], dwell_s: -5}"),
        ["12:46: tasks[0].dwell_s: must be greater than 0, got -5"],
    ),
    "zero_rate": (
        MISSION + "auction: {rate_hz: 0}\n",
        ["13:20: auction.rate_hz: must be greater than 0, got 0"],
    ),
    "short_vector": (
        MISSION.replace("start_m: [0, 0, 1]", "start_m: [0, 0]"),
        ["8:14: agents[0].start_m: expected 3 items, got 2"],
    ),
    "bad_enum": (
        MISSION.replace("type: tunnels", "type: tunels"),
        [
            "4:21: map.generator.type: 'tunels' is not one of tunnels, cave (did you mean 'tunnels'?)"
        ],
    ),
    "missing_library": (
        MISSION.replace(LIB, "nowhere.yaml"),
        ["7:14: agents[0].library: file not found: nowhere.yaml"],
    ),
    "missing_map_file": (
        MISSION.replace("generator: {type: tunnels, seed: 1}", "file: mine.npz"),
        ["4:9: map.file: file not found: mine.npz"],
    ),
    "map_file_and_generator": (
        MISSION.replace("map:\n", "map:\n  file: x.npz\n"),
        [
            "4:9: map.file: file not found: x.npz",
            "5:14: map: give either 'file' or 'generator', not both",
        ],
    ),
    "duplicate_agent": (
        MISSION.replace(
            "tasks:", f"  - {{name: a, library: {LIB}, start_m: [0, 0, 1], speed_mps: 1}}\ntasks:"
        ),
        ["11:12: agents[1].name: duplicate agent name 'a' (first defined at line 6)"],
    ),
    "duplicate_system_id": (
        MISSION.replace("    speed_mps: 1\n", "    speed_mps: 1\n    system_id: 1\n").replace(
            "tasks:",
            f"  - {{name: b, system_id: 1, library: {LIB}, start_m: [0, 0, 1], speed_mps: 1}}\ntasks:",
        ),
        ["12:26: agents[1].system_id: duplicate system id 1 (also agent 'a')"],
    ),
    "duplicate_task": (
        MISSION + "  - {id: T1, location_m: [3, 2, 1]}\n",
        ["13:10: tasks[1].id: duplicate task id 'T1' (first defined at line 12)"],
    ),
    "missing_capability": (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3], requires: gas_sensor}"),
        ["12:47: tasks[0].requires: no agent has capability 'gas_sensor' (agents have: camera)"],
    ),
    "close_capability": (
        MISSION.replace("[camera]", "[gas_sensor]").replace(
            "[1, 2, 3]}", "[1, 2, 3], requires: gas_sensr}"
        ),
        [
            "12:47: tasks[0].requires: no agent has capability 'gas_sensr' "
            "(did you mean 'gas_sensor'?) (agents have: gas_sensor)"
        ],
    ),
    "unknown_fault_agent": (
        MISSION + "faults:\n  - {agent: b, fail_at_s: 3}\n",
        ["14:13: faults[0].agent: unknown agent 'b'"],
    ),
    "library_undeclared_condition": (
        "kind: CapabilityLibrary\nname: l\nactions:\n  - name: Arm\n    post: [Is armed]\n"
        "  - name: Fly\n    pre: [Is armd]\n    post: [Flying]\n",
        [
            "7:11: actions[1].pre[0]: condition 'Is armd' is not produced by any action nor "
            "declared in 'conditions' (did you mean 'Is armed'?)"
        ],
    ),
    "library_duplicate_action": (
        "kind: CapabilityLibrary\nname: l\nactions:\n  - name: Arm\n    post: [Is armed]\n"
        "  - name: Arm\n    post: [Armed]\n",
        ["6:11: actions[1].name: duplicate action 'Arm' (first defined at line 4)"],
    ),
    "library_negative_cost": (
        "kind: CapabilityLibrary\nname: l\nactions:\n  - {name: Arm, post: [Is armed], cost: -1}\n",
        ["4:41: actions[0].cost: must be greater than 0, got -1"],
    ),
    "library_no_post": (
        "kind: CapabilityLibrary\nname: l\nactions:\n  - {name: Arm}\n",
        ["4:5: actions[0]: missing required field 'post'"],
    ),
    "library_bad_goal": (
        "kind: CapabilityLibrary\nname: l\nactions:\n  - {name: Fly, post: [Flying]}\n"
        "goals:\n  tasks: {inspect: Flyin}\n",
        [
            "6:20: goals.tasks.inspect: goal 'Flyin' is not produced by any action (did you mean 'Flying'?)"
        ],
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_document(tmp_path: Path, case: str) -> None:
    text, expected = CASES[case]
    path = write(tmp_path, f"{case}.yaml", text)
    code, out = validate(path)
    assert code == 1
    assert out.splitlines() == [f"{path}:{line}" for line in expected]


def test_json_format(tmp_path: Path) -> None:
    path = write(tmp_path, "m.yaml", MISSION.replace("speed_mps: 1", "speed_mps: 0"))
    code, out = validate(path, fmt="json")
    assert code == 1
    assert json.loads(out) == [
        {
            "file": str(path),
            "line": 9,
            "column": 16,
            "path": "agents[0].speed_mps",
            "message": "agents[0].speed_mps: must be greater than 0, got 0",
        }
    ]


def test_json_format_valid_is_empty_list(tmp_path: Path) -> None:
    path = write(tmp_path, "m.yaml", MISSION)
    assert validate(path, fmt="json") == (0, "[]\n")


def test_github_format(tmp_path: Path) -> None:
    path = write(tmp_path, "m.yaml", MISSION.replace("speed_mps: 1", "speed_mps: 0"))
    code, out = validate(path, fmt="github")
    assert code == 1
    assert out == (
        f"::error file={path},line=9,col=16::agents[0].speed_mps: must be greater than 0, got 0\n"
    )


def test_library_problem_reported_once_at_library(tmp_path: Path) -> None:
    lib = write(
        tmp_path,
        "lib.yaml",
        "kind: CapabilityLibrary\nname: l\nactions:\n  - {name: Arm, post: [Is armed], cost: 0}\n",
    )
    mission = write(tmp_path, "m.yaml", MISSION.replace(LIB, "lib.yaml"))
    code, out = validate(tmp_path)
    assert code == 1
    assert out.splitlines() == [f"{lib}:4:41: actions[0].cost: must be greater than 0, got 0"]
    assert mission.exists()


def test_mission_library_without_default_goal(tmp_path: Path) -> None:
    write(
        tmp_path,
        "lib.yaml",
        "kind: CapabilityLibrary\nname: l\nactions:\n"
        "  - {name: Go, primitive: follow_path, post: [At goal point]}\n",
    )
    path = write(tmp_path, "m.yaml", MISSION.replace(LIB, "lib.yaml"))
    code, out = validate(path)
    assert code == 1
    assert out.splitlines() == [
        f"{path}:7:14: agents[0].library: library 'l' cannot achieve the default behaviour goal "
        "'At home' (return home and land); add an action for it or set goals.default"
    ]


def test_missing_path_and_empty_folder(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    code, out = validate(tmp_path / "nope.yaml", tmp_path / "empty")
    assert code == 1
    assert out.splitlines() == [
        f"{tmp_path / 'empty'}:1:1: no YAML files in this folder",
        f"{tmp_path / 'nope.yaml'}:1:1: file not found",
    ]


def test_several_problems_are_all_reported_in_order(tmp_path: Path) -> None:
    text = MISSION.replace("speed_mps: 1", "speed_mps: -1").replace("[0, 0, 1]", "[0, 0]")
    path = write(tmp_path, "m.yaml", text)
    code, out = validate(path)
    assert code == 1
    assert [line.split(": ", 1)[0] for line in out.splitlines()] == [f"{path}:8:14", f"{path}:9:16"]


def test_cross_references_of_the_parts_that_pass_the_schema(tmp_path: Path) -> None:
    # One run shows everything it can: a schema problem in the map and in a task does not hide
    # the duplicate task id, the missing capability and the missing library elsewhere.
    text = (
        MISSION.replace("seed: 1", "seed: one")
        .replace("[1, 2, 3]}", "[1, 2, 3], requires: gas_sensor}")
        .replace(f"library: {LIB}", "library: nowhere.yaml")
        + "  - {id: T1, location_m: [3, 2, 1]}\n"
        + "  - {id: T3, location_m: [3, 2]}\n"
    )
    path = write(tmp_path, "m.yaml", text)
    code, out = validate(path)
    assert code == 1
    assert out.splitlines() == [
        f"{path}:4:36: map.generator.seed: expected an integer, got string 'one'",
        f"{path}:7:14: agents[0].library: file not found: nowhere.yaml",
        f"{path}:12:47: tasks[0].requires: no agent has capability 'gas_sensor' "
        "(agents have: camera)",
        f"{path}:13:10: tasks[1].id: duplicate task id 'T1' (first defined at line 12)",
        f"{path}:14:26: tasks[2].location_m: expected 3 items, got 2",
    ]


def test_no_agent_conclusions_from_an_agent_that_failed_the_schema(tmp_path: Path) -> None:
    # agents[1] failed, so it may well carry gas_sensor and be the faults' agent 'b': saying
    # "no agent has" would be a guess.
    text = (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3], requires: gas_sensor}").replace(
            "tasks:", f"  - {{name: b, speed_mps: 0, library: {LIB}, start_m: [0, 0, 1]}}\ntasks:"
        )
        + "faults:\n  - {agent: b, fail_at_s: 3}\n"
    )
    path = write(tmp_path, "m.yaml", text)
    code, out = validate(path)
    assert code == 1
    assert out.splitlines() == [
        f"{path}:11:26: agents[1].speed_mps: must be greater than 0, got 0",
    ]


def test_library_cross_references_beside_a_schema_problem(tmp_path: Path) -> None:
    text = (
        "kind: CapabilityLibrary\nname: l\nactions:\n  - {name: Arm, post: [Is armed]}\n"
        "  - {name: Arm, post: [Armed], cost: x}\n  - {name: Fly, post: [Flying]}\n"
        "  - {name: Fly, post: [Flying]}\n"
    )
    path = write(tmp_path, "lib.yaml", text)
    code, out = validate(path)
    assert code == 1
    assert out.splitlines() == [
        f"{path}:5:38: actions[1].cost: expected a number, got string 'x'",
        f"{path}:7:12: actions[3].name: duplicate action 'Fly' (first defined at line 6)",
    ]
