"""Trails and headings for the console: thinned paths and the direction of travel."""

from __future__ import annotations

import itertools
import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from missionctl.service.trails import decimate, heading_deg
from tests.service.conftest import MakeServed, api_client, steps

coordinate = st.floats(-100, 100, allow_nan=False)
points = st.lists(st.tuples(coordinate, coordinate, coordinate), min_size=1, max_size=60)


@given(points, st.floats(0.05, 20.0))
def test_a_trail_is_the_path_thinned_to_about_one_point_per_step(path: Any, step_m: float) -> None:
    trail = decimate(path, step_m)
    assert trail[0] == pytest.approx(list(path[0]), abs=0.006)
    assert trail[-1] == pytest.approx(list(path[-1]), abs=0.006)
    # In order, each kept point one of the path's: a walk along the path meets them all.
    k = 0
    for p in path:
        if k < len(trail) and math.dist(p, trail[k]) <= 0.01:
            k += 1
    assert k == len(trail)
    flown = sum(math.dist(a, b) for a, b in itertools.pairwise(path))
    assert len(trail) <= flown / step_m + 2


def test_heading_is_the_direction_of_the_last_horizontal_move() -> None:
    assert heading_deg([]) is None
    assert heading_deg([(0, 0, 1)]) is None
    assert heading_deg([(0, 0, 1), (0, 0, 2)]) is None  # straight up: no heading yet
    assert heading_deg([(0, 0, 1), (1, 0, 1)]) == 0.0  # east
    assert heading_deg([(0, 0, 1), (0, 1, 1)]) == 90.0  # north
    assert heading_deg([(0, 0, 1), (-1, 0, 1), (-1, 0, 2), (-1, 0, 3)]) == 180.0  # west, climbing
    assert heading_deg([(0, 0, 1), (1, -1, 1)]) == -45.0


def test_agents_carry_heading_and_capabilities_and_trails_are_served(
    make_served: MakeServed,
) -> None:
    served = make_served()
    with api_client(served) as client:
        before = {a["name"]: a for a in client.get("/api/agents").json()}
        assert {n: a["heading_deg"] for n, a in before.items()} == dict.fromkeys(before)
        assert before["uav2"]["capabilities"] == ["gas_sensor"]
        assert before["uav1"]["capabilities"] == []
        steps(served, 60)  # 12 s: every agent took off and flies to its first task
        agents = {a["name"]: a for a in client.get("/api/agents").json()}
        trails = client.get("/api/trails", params={"step_m": 0.5}).json()
    assert set(trails) == {"uav1", "uav2", "uav3"}
    for name, trail in trails.items():
        assert trail[0] == agents[name]["home_m"]
        path = served.run.tracker.paths[name]
        assert trail[-1] == pytest.approx(list(path[-1]), abs=0.006)
        assert len(trail) >= 3
        # One point per bucket of 0.5 m flown: no two in a row more than two buckets and one
        # step (0.2 s at 1 m/s, up and along) apart.
        assert all(math.dist(a, b) <= 1.0 + 0.3 for a, b in itertools.pairwise(trail))
        # The heading is the way the last horizontal move went, measured on the path itself.
        (x0, y0, _), (x1, y1, _) = next(
            (path[k], path[-1])
            for k in range(len(path) - 2, -1, -1)
            if math.hypot(path[-1][0] - path[k][0], path[-1][1] - path[k][1]) >= 0.05
        )
        expected = math.degrees(math.atan2(y1 - y0, x1 - x0))
        assert agents[name]["heading_deg"] == pytest.approx(expected, abs=0.06)


def test_trails_refuse_a_step_out_of_bounds(make_served: MakeServed) -> None:
    with api_client(make_served()) as client:
        r = client.get("/api/trails", params={"step_m": 0})
    assert r.status_code == 422 and "step_m" in r.json()["detail"]
