"""No path, bid or shortcut of a planner with a flight ceiling goes above it."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from missionctl.errors import NoPath
from missionctl.maps import FREE, generate_tunnels
from missionctl.planning import Planner
from missionctl.spec.model import RiskParams

CEILING_M = 1.5
#: generate_tunnels puts rock at z <= 0.5 m (voxel centres): the floor's top face is 0.75 m.
FLOOR_TOP_M = 0.75


@pytest.fixture(scope="module")
def tunnels():  # type: ignore[no-untyped-def]
    return generate_tunnels(seed=3, size_m=(60.0, 40.0, 6.0))


@pytest.fixture(scope="module")
def planners(tunnels):  # type: ignore[no-untyped-def]
    return Planner(tunnels, RiskParams()), Planner(tunnels, RiskParams(), ceiling_m=CEILING_M)


def sampled(waypoints: tuple) -> np.ndarray:
    """Points every 5 cm along a polyline."""
    pts = np.asarray(waypoints, dtype=float)
    out = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(2, int(np.linalg.norm(b - a) / 0.05) + 1)
        out.append(a + np.linspace(0, 1, n)[1:, None] * (b - a))
    return np.concatenate(out)


def test_paths_stay_under_the_ceiling_and_would_not_without_it(tunnels, planners) -> None:  # type: ignore[no-untyped-def]
    free_planner, capped = planners
    rng = np.random.default_rng(0)
    cells = tunnels.index_to_world(np.argwhere(tunnels.state == FREE))
    low = cells[cells[:, 2] <= FLOOR_TOP_M + CEILING_M - 0.25]
    highest_free = highest_capped = 0.0
    for _ in range(12):
        start, goal = low[rng.choice(len(low), 2, replace=False)]
        free_path = free_planner.path(start, goal)
        path = capped.path(start, goal)
        highest_free = max(highest_free, sampled(free_path.waypoints_m)[:, 2].max())
        highest_capped = max(highest_capped, sampled(path.waypoints_m)[:, 2].max())
        # The capped graph is a subgraph: its least cost is never below the uncapped one.
        assert capped.cost(start, goal) >= free_planner.cost(start, goal) - 1e-6
    assert highest_capped <= FLOOR_TOP_M + CEILING_M + 1e-9
    # Without the ceiling, risk-aware paths rise towards the middle of the 3-4 m drifts.
    assert highest_free > FLOOR_TOP_M + CEILING_M


def test_a_goal_above_the_ceiling_is_refused_with_the_reason(planners) -> None:  # type: ignore[no-untyped-def]
    _, capped = planners
    with pytest.raises(NoPath) as err:
        capped.node_at((4.0, 20.0, 3.0), "goal")
    # The words of missionctl.maps.diagnosis; the nearest free point is under the ceiling.
    assert str(err.value) == (
        "goal (4.00, 20.00, 3.00) is above the flight ceiling (1.5 m above the floor; "
        "2.25 m here), 1.0 m from free space; nearest free point (4.00, 20.00, 2.00)"
    )
    lengths = capped.length_matrix_m([(4.0, 20.0, 1.5)], [(10.0, 20.0, 1.5)])
    assert np.isfinite(lengths).all()
    high = capped.nodes_at([(4.0, 20.0, 3.0)])
    assert high.tolist() == [-1]
