"""Numbers: one rule (finite, within its unit's bound) for the schemas, the flags and fault files."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from missionctl.spec.numbers import MAX_BY_UNIT, max_for, number_problem
from missionctl.spec.schema import schema_for
from tests.spec.helpers import MISSION, validate, write


def numeric_fields(node: Any, name: str | None = None) -> list[tuple[str, dict[str, Any]]]:
    """(field name, schema) of every number or integer the schema holds, vec3 items as 'vec3'."""
    found: list[tuple[str, dict[str, Any]]] = []
    stack: list[tuple[str | None, Any]] = [(name, node)]
    while stack:
        key, current = stack.pop()
        if isinstance(current, dict):
            if current.get("type") in ("number", "integer"):
                found.append((key or "?", current))
            for k, v in current.items():
                if k == "properties":
                    stack.extend(v.items())
                elif k == "items":
                    stack.append((key, v))
                elif k == "vec3":
                    stack.append(("vec3", v))
                elif isinstance(v, dict | list):
                    stack.append((None, v))
        elif isinstance(current, list):
            stack.extend((None, v) for v in current)
    return found


@pytest.mark.parametrize("kind", ["Mission", "CapabilityLibrary"])
def test_every_number_in_the_schemas_has_its_units_bound(kind: str) -> None:
    fields = numeric_fields(schema_for(kind))
    assert len(fields) >= (30 if kind == "Mission" else 1)
    for name, schema in fields:
        if name == "vec3":
            bound = MAX_BY_UNIT["_m"]
            assert (schema["minimum"], schema["maximum"]) == (-bound, bound)
        else:
            # A field may be tighter than its unit (settle_timeout_s: an hour), never looser.
            bound = max_for(name)
            assert bound is not None and schema.get("maximum", math.inf) <= bound, name


CASES = {
    "nan_priority": (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3], priority: .nan}"),
        ["12:47: tasks[0].priority: must be a finite number, got .nan"],
    ),
    "nan_added_at": (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3], added_at_s: .NaN}"),
        ["12:49: tasks[0].added_at_s: must be a finite number, got .nan"],
    ),
    "inf_speed": (
        MISSION.replace("speed_mps: 1", "speed_mps: .inf"),
        ["9:16: agents[0].speed_mps: must be a finite number, got .inf"],
    ),
    "nan_in_a_point": (
        MISSION.replace("[0, 0, 1]", "[0, -.inf, 1]"),
        ["8:18: agents[0].start_m[1]: must be a finite number, got -.inf"],
    ),
    "nan_cost_scale": (
        MISSION.replace("    speed_mps: 1\n", "    speed_mps: 1\n    cost_scale: .nan\n"),
        ["10:17: agents[0].cost_scale: must be a finite number, got .nan"],
    ),
    "huge_integer": (
        MISSION.replace("seed: 1", "seed: " + "9" * 400),
        ["4:36: map.generator.seed: must be at most 4294967295, got an integer of 400 digits"],
    ),
    "huge_rate": (
        MISSION + "auction: {rate_hz: 1.0e+308}\n",
        ["13:20: auction.rate_hz: must be at most 10, got 1e+308"],
    ),
    "far_point": (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3.0e+6]}"),
        ["12:33: tasks[0].location_m[2]: must be at most 100000, got 3000000"],
    ),
    "inf_takeoff_height": (
        MISSION.replace("    speed_mps: 1\n", "    speed_mps: 1\n    takeoff_height_m: .inf\n"),
        ["10:23: agents[0].takeoff_height_m: must be a finite number, got .inf"],
    ),
    # YAML's true is Python's 1: a boolean must not pass for a number, nor for an integer.
    "boolean_dwell": (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3], dwell_s: true}"),
        ["12:46: tasks[0].dwell_s: expected a number, got boolean true"],
    ),
    "boolean_system_id": (
        MISSION.replace("    speed_mps: 1\n", "    speed_mps: 1\n    system_id: true\n"),
        ["10:16: agents[0].system_id: expected an integer, got boolean true"],
    ),
    "boolean_rate": (
        MISSION + "auction: {rate_hz: false}\n",
        ["13:20: auction.rate_hz: expected a number, got boolean false"],
    ),
    "nan_vertical_speed": (
        MISSION.replace("    speed_mps: 1\n", "    speed_mps: 1\n    vertical_speed_mps: .nan\n"),
        ["10:25: agents[0].vertical_speed_mps: must be a finite number, got .nan"],
    ),
    "inf_heartbeat_timeout": (
        MISSION + "auction: {heartbeat_timeout_s: .inf}\n",
        ["13:32: auction.heartbeat_timeout_s: must be a finite number, got .inf"],
    ),
    "nan_idle_timeout": (
        MISSION + "default_behaviour: {idle_timeout_s: .nan}\n",
        ["13:37: default_behaviour.idle_timeout_s: must be a finite number, got .nan"],
    ),
    "nan_dwell": (
        MISSION.replace("[1, 2, 3]}", "[1, 2, 3], dwell_s: .nan}"),
        ["12:46: tasks[0].dwell_s: must be a finite number, got .nan"],
    ),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_numbers_that_are_not_numbers_are_refused(tmp_path: Path, case: str) -> None:
    text, expected = CASES[case]
    path = write(tmp_path, f"{case}.yaml", text)
    code, out = validate(path)
    assert (code, out.splitlines()) == (1, [f"{path}:{line}" for line in expected])


def test_number_problem_is_the_rule_of_the_flags() -> None:
    assert number_problem("fail_at_s", 12.5) is None
    assert number_problem("fail_at_s", float("inf")) == "must be a finite number, got .inf"
    assert number_problem("fail_at_s", 1e7) == "must be at most 1000000 in size, got 10000000"
    assert number_problem("location_m", -1e6) == "must be at most 100000 in size, got -1000000"
    assert number_problem("description", 1e300) is None  # no unit, no bound
