"""Every example mission's agent starts and task locations are free and mutually reachable."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from missionctl.maps import load_map
from missionctl.planning import Planner
from missionctl.spec import load_mission

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MISSIONS = sorted(p for p in EXAMPLES.glob("**/*.yaml") if "kind: Mission" in p.read_text())


@pytest.mark.parametrize("path", MISSIONS, ids=[p.parent.name + "/" + p.name for p in MISSIONS])
def test_starts_and_tasks_are_free_and_reachable(path: Path) -> None:
    mission = load_mission(path)
    vm = load_map(mission.map, path.parent, free_seeds_m=[a.start_m for a in mission.agents])
    points = {f"agent {a.name}": a.start_m for a in mission.agents}
    points |= {f"task {t.id}": t.location_m for t in mission.tasks}
    not_free = [name for name, p in points.items() if not vm.is_free(p)]
    assert not_free == []
    planner = Planner(vm, mission.map.risk)
    coords = np.array(list(points.values()))
    first = next(iter(points.values()))
    lengths = planner.lengths_m(coords, first)
    unreachable = [name for name, d in zip(points, lengths, strict=True) if not np.isfinite(d)]
    assert unreachable == []


def test_field_demo_resembles_the_reference_field_test() -> None:
    # The reference field test: about 200 m of drifts, 143.7 m from the start to the tasks.
    mission = load_mission(EXAMPLES / "field_demo" / "mission.yaml")
    vm = load_map(mission.map)
    free_m3 = vm.counts()["free"] * vm.resolution_m**3
    # About 4.5 m x 3.5 m of cross-section: 150-300 m of drifts.
    assert 150 * 4.5 * 3.5 < free_m3 < 300 * 4.5 * 3.5
