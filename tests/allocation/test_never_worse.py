"""Plans only get better: a mission with no new events never ends worse than its first plan.

Each reference scenario is flown twice in the dry run, with its operator events and faults taken
out: once by ``bundle`` (a round every 5 s and at every finish, each starting from the
incumbent queues), and once by a policy defined here that flies ``bundle``'s round-1 plan
unchanged. The re-planning mission may not end later or fly farther. Cave scenario 3 is
scenario 1 with a fault, so without events it is scenario 1.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import pytest

from benchmarks.reference_experiments import CAVE, MINE, cave_scenarios, field_scenario
from missionctl.allocation import (
    Allocation,
    AllocationPolicy,
    RoundProblem,
    make_policy,
    register_policy,
    unregister_policy,
)
from missionctl.dry_run import run_mission
from missionctl.maps import load_map
from missionctl.maps.loading import load_mission_map
from missionctl.planning import Planner
from missionctl.report import MissionReport
from missionctl.spec import MapSpec, Mission, load_mission
from tests.conftest import EXAMPLES, FIELD_DEMO


class _FirstPlanFlown(AllocationPolicy):
    """``bundle``'s first plan, then every agent keeps its queue as it is."""

    name = "test_first_plan_flown"
    summary = "bundle's round-1 plan, never changed"
    plans_queues = True

    def allocate(self, problem: RoundProblem) -> Allocation:
        if not any(a.queue for a in problem.agents):
            inner = dataclasses.replace(self.settings, policy="bundle")
            return make_policy(inner).allocate(problem)
        announced = {t.id for t in problem.tasks}
        return Allocation(
            {
                a.name: tuple(t for t in a.queue if t in announced and t != a.executing)
                for a in problem.agents
            },
            "none",
            0.0,
        )


@pytest.fixture(scope="module", autouse=True)
def first_plan_policy() -> Iterator[None]:
    register_policy(_FirstPlanFlown)
    yield
    unregister_policy(_FirstPlanFlown.name)


def _scenarios() -> Iterator[tuple[str, Mission, object]]:
    for label, path in [
        ("field demo", FIELD_DEMO),
        ("cave s1", EXAMPLES / "cave" / "scenario_1.yaml"),
        ("cave s2", EXAMPLES / "cave" / "scenario_2.yaml"),
    ]:
        mission = load_mission(path)
        yield label, mission, load_mission_map(mission)
    cave = load_map(MapSpec(file=CAVE))
    caves = cave_scenarios(cave)
    yield "LTU (i)", caves["cave (i)"], cave
    yield "LTU (ii)", caves["cave (ii)"], cave
    yield "GM-KUM field", field_scenario(load_map(MapSpec(file=MINE))), None


@pytest.fixture(scope="module")
def flown() -> dict[str, tuple[MissionReport, MissionReport]]:
    out: dict[str, tuple[MissionReport, MissionReport]] = {}
    planners: dict[int, Planner] = {}
    for label, mission, vm in _scenarios():
        vm = vm if vm is not None else load_map(mission.map)
        planner = planners.setdefault(id(vm), Planner(vm, mission.map.risk))
        quiet = dataclasses.replace(
            mission,
            tasks=tuple(t for t in mission.tasks if t.added_at_s <= 0 and t.cancel_at_s is None),
            faults=(),
            # A budget the search never reaches, so that both runs plan the same round 1.
            auction=dataclasses.replace(mission.auction, plan_budget_ms=60_000.0),
        )
        reports = [
            run_mission(quiet, policy=name, voxel_map=vm, planner=planner)
            for name in ("bundle", _FirstPlanFlown.name)
        ]
        out[label] = (reports[0], reports[1])
    return out


@pytest.mark.parametrize(
    "label", ["field demo", "cave s1", "cave s2", "LTU (i)", "LTU (ii)", "GM-KUM field"]
)
def test_replanning_never_ends_later_or_flies_farther_than_the_first_plan(
    flown: dict[str, tuple[MissionReport, MissionReport]], label: str
) -> None:
    replanned, first = flown[label]
    assert all(t.finished_s is not None for t in replanned.tasks)
    assert replanned.duration_s <= first.duration_s
    assert replanned.total_distance_m <= first.total_distance_m + 1e-6
