"""``validate`` accepts a mission if and only if ``run`` can start on it.

"Start" is the pre-flight: loading the mission, and building its dry run's ``MissionRun`` (faults and
scripted events, the map, every point against it, reachability, the agents' trees, the fleet),
all before the first step. Hypothesis changes one thing at a time in a small valid mission on a
small map, from the values that broke the two apart (NaN, infinities, 400-digit integers, the
edges of every bound) to libraries whose trees cannot be built.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from missionctl.dry_run import dry_run
from missionctl.errors import MissionctlError
from missionctl.maps import FREE, OCCUPIED, VoxelMap
from missionctl.maps.pointcheck import validate_with_map
from missionctl.mission.behaviour import library_problems
from missionctl.spec import load_mission
from tests.bt.libraries import CYCLE_TEXT, REFERENCE_TEXT, with_chain, with_diamonds


def room() -> VoxelMap:
    """A closed 10 x 10 x 3 m room at 0.5 m: every free point reaches every other."""
    state = np.full((20, 20, 6), OCCUPIED, dtype=np.uint8)
    state[1:19, 1:19, 1:5] = FREE
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)


BASE: dict[str, Any] = {
    "kind": "Mission",
    "name": "iff",
    "map": {"file": "room.npz", "risk": {"radius_m": 1.0}},
    "agents": [
        {"name": "a", "library": "lib.yaml", "start_m": [1.25, 1.25, 1.0], "speed_mps": 1.0},
        {
            "name": "b",
            "library": "lib.yaml",
            "start_m": [2.25, 1.25, 1.0],
            "speed_mps": 2.0,
            "system_id": 2,
        },
    ],
    "tasks": [
        {"id": "T1", "location_m": [7.25, 7.25, 1.5], "dwell_s": 2},
        {"id": "T2", "location_m": [4.25, 6.25, 1.0], "added_at_s": 5, "priority": 1},
    ],
    "auction": {"rate_hz": 0.5, "heartbeat_timeout_s": 5, "reallocation": {"timeout_s": 10}},
    "default_behaviour": {"idle_timeout_s": 5},
    "faults": [{"agent": "b", "fail_at_s": 20}],
}
#: Where a number can be changed, and which numbers to try there.
FIELDS: list[tuple[str | int, ...]] = [
    ("agents", 0, "speed_mps"),
    ("agents", 0, "vertical_speed_mps"),
    ("agents", 1, "cost_scale"),
    ("agents", 1, "takeoff_height_m"),
    ("agents", 1, "system_id"),
    ("agents", 0, "start_m", 2),
    ("tasks", 0, "dwell_s"),
    ("tasks", 0, "location_m", 0),
    ("tasks", 1, "priority"),
    ("tasks", 1, "added_at_s"),
    ("tasks", 1, "cancel_at_s"),
    ("auction", "rate_hz"),
    ("auction", "heartbeat_timeout_s"),
    ("auction", "priority_weight"),
    ("auction", "reallocation", "timeout_s"),
    ("default_behaviour", "idle_timeout_s"),
    ("map", "risk", "radius_m"),
    ("faults", 0, "fail_at_s"),
]
EDGES = [math.nan, math.inf, -math.inf, 10**400, -(10**30), 2**64, 1e308, -1.0, 0, 1e-9, 0.5]
BOUNDS = [3, 10, 11, 100, 101, 255, 256, 100_000, 100_001, 1_000_000, 1_000_001]
NUMBERS = (
    st.sampled_from(EDGES)
    | st.sampled_from(BOUNDS)
    | st.floats(0.01, 50.0)
    | st.integers(0, 300)
    | st.floats(allow_nan=True, allow_infinity=True)
)
#: Libraries: the reference, ones synthesis refuses (a cycle, diamonds, a deep chain), and one
#: whose trees run a primitive no vehicle provides.
LIBRARIES = {
    "reference": REFERENCE_TEXT,
    "unbound": REFERENCE_TEXT.replace(
        "  - name: Arm\n", "  - name: Arm\n    primitive: arm_motors\n"
    ),
    "cycle": CYCLE_TEXT,
    "diamonds": with_diamonds(20),
    "deep": with_chain(161),
}


def put(doc: dict[str, Any], path: tuple[str | int, ...], value: object) -> None:
    target: Any = doc
    for key in path[:-1]:
        target = target[key]
    target[path[-1]] = value


def yaml_number(value: float | int) -> str:
    """A number as YAML 1.1 reads it back (PyYAML needs '.nan', '.inf' and a dot in floats)."""
    if isinstance(value, int):
        return str(value)
    if math.isnan(value):
        return ".nan"
    if math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    text = repr(value)
    if "e" in text and "." not in text.split("e")[0]:
        mantissa, exponent = text.split("e")
        text = f"{mantissa}.0e{exponent}"
    return text


def write_case(
    folder: Path, doc: dict[str, Any], library: str, numbers: dict[str, str] | None = None
) -> Path:
    """The mission and its library; ``numbers`` replaces placeholder scalars by number text
    (PyYAML dumps NaN and large floats in forms that are not what a user writes)."""
    (folder / "lib.yaml").write_text(library)
    text = yaml.safe_dump(doc, sort_keys=False)
    for placeholder, number in (numbers or {}).items():
        text = text.replace(placeholder, number)
    path = folder / "mission.yaml"
    path.write_text(text)
    return path


def validate_ok(path: Path) -> bool:
    report = validate_with_map([path], library_checks=[library_problems])
    return report.ok


def run_starts(path: Path) -> bool:
    try:
        dry_run(load_mission(path))
    except MissionctlError:
        return False
    return True


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("iff")
    room().save(path / "room.npz")
    return path


def test_the_base_mission_is_valid_and_starts(folder: Path) -> None:
    path = write_case(folder, json.loads(json.dumps(BASE)), LIBRARIES["reference"])
    assert validate_ok(path) and run_starts(path)


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    st.lists(st.tuples(st.sampled_from(FIELDS), NUMBERS), max_size=2),
    st.sampled_from(["reference"] * 5 + sorted(set(LIBRARIES) - {"reference"})),
)
def test_validate_accepts_exactly_what_run_can_start(
    folder: Path, changes: list[tuple[tuple[str | int, ...], float | int]], library: str
) -> None:
    doc = json.loads(json.dumps(BASE))
    numbers: dict[str, str] = {}
    for i, (path, value) in enumerate(changes):
        numbers[f"number_{i}_here"] = yaml_number(value)
        put(doc, path, f"number_{i}_here")
    case = write_case(folder, doc, LIBRARIES[library], numbers)
    # About a third of the cases are valid (a run of 400 once: 120 both, 280 neither).
    assert validate_ok(case) == run_starts(case), case.read_text()
