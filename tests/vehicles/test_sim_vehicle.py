"""The dry-run vehicle: kinematics on the virtual clock, checked against the map."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from missionctl.bt.primitives import Outcome
from missionctl.errors import MissionError
from missionctl.maps import FREE, OCCUPIED, VoxelMap
from missionctl.vehicles.sim import SimVehicle


def _box_map() -> VoxelMap:
    """A 20 x 10 x 6 m room at 0.5 m with a rock floor and a pillar at x 9-11 m, y 0-6 m."""
    state = np.full((40, 20, 12), FREE, dtype=np.uint8)
    state[:, :, 0] = OCCUPIED
    state[18:22, 0:12, :] = OCCUPIED
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)


def _flying(grid: VoxelMap, start=(2.0, 2.0, 0.5), speed: float = 2.0) -> SimVehicle:
    v = SimVehicle("uav1", start_m=start, grid=grid, speed_mps=speed, vertical_speed_mps=0.5)
    assert v.set_home() is Outcome.SUCCESS and v.arm() is Outcome.SUCCESS
    assert v.set_offboard() is Outcome.SUCCESS
    assert v.takeoff(1.5) is Outcome.RUNNING
    for _ in range(30):
        v.advance(0.1)
    assert v.takeoff(1.5) is Outcome.SUCCESS and v.is_flying()
    return v


def test_takeoff_climbs_at_vertical_speed() -> None:
    grid = _box_map()
    v = SimVehicle("uav1", start_m=(2.0, 2.0, 0.5), grid=grid, speed_mps=2, vertical_speed_mps=0.5)
    assert v.takeoff(1.5) is Outcome.FAILURE  # not armed, not in offboard
    v.arm(), v.set_offboard()
    assert v.takeoff(1.5) is Outcome.RUNNING
    v.advance(1.0)
    assert v.position_m()[2] == pytest.approx(1.0) and not v.is_flying()
    v.advance(2.0)
    assert v.position_m()[2] == pytest.approx(2.0) and v.is_flying()
    assert v.distance_m == pytest.approx(1.5)


def test_goto_moves_at_speed_and_lands_on_the_floor() -> None:
    v = _flying(_box_map())
    assert v.goto((6.0, 2.0, 2.0)) is Outcome.RUNNING
    v.advance(1.0)
    assert v.position_m() == pytest.approx((4.0, 2.0, 2.0))
    v.advance(1.0)
    assert v.goto((6.0, 2.0, 2.0)) is Outcome.SUCCESS
    assert v.distance_m == pytest.approx(1.5 + 4.0)
    assert v.land() is Outcome.RUNNING
    for _ in range(40):
        v.advance(0.1)
    assert v.land() is Outcome.SUCCESS and v.is_landed() and not v.is_armed()
    assert v.position_m() == pytest.approx((6.0, 2.0, 0.5))


def test_flying_into_rock_raises_naming_agent_and_point() -> None:
    v = _flying(_box_map())
    with pytest.raises(
        MissionError, match=r"agent 'uav1' would enter rock at \(8\.7\d, 2\.00, 2\.00\)"
    ):
        v.goto((15.0, 2.0, 2.0))


def test_start_in_rock_is_refused() -> None:
    with pytest.raises(
        MissionError, match=r"agent 'uav7': start position \(10\.00, 1\.00, 1\.00\)"
    ):
        SimVehicle("uav7", start_m=(10.0, 1.0, 1.0), grid=_box_map(), speed_mps=1)


def test_failed_vehicle_stops_dead() -> None:
    v = _flying(_box_map())
    v.goto((6.0, 2.0, 2.0))
    v.advance(0.5)
    here = v.position_m()
    v.fail()
    v.advance(5.0)
    assert v.position_m() == here and v.fault() == "failed"
    assert v.goto((2.0, 2.0, 2.0)) is Outcome.FAILURE and v.land() is Outcome.FAILURE


def _crosses_pillar(a: tuple[float, ...], b: tuple[float, float]) -> bool:
    """Whether the segment a-b, seen from above, meets the pillar's voxels (slab test)."""
    lo, hi = (8.75, -0.25), (10.75, 5.75)  # voxel faces of state[18:22, 0:12]
    t0, t1 = 0.0, 1.0
    for k in range(2):
        d = b[k] - a[k]
        if abs(d) < 1e-12:
            if not lo[k] <= a[k] <= hi[k]:
                return False
            continue
        u, w = sorted(((lo[k] - a[k]) / d, (hi[k] - a[k]) / d))
        t0, t1 = max(t0, u), min(t1, w)
    return t0 <= t1


@settings(max_examples=40, deadline=None)
@given(
    x=st.floats(0.5, 19.0),
    y=st.floats(0.5, 9.0),
    z=st.floats(1.0, 5.5),
)
# Sampling every quarter voxel missed this corner of the pillar: the vehicle was inside it at
# step 38. The exact traversal refuses the goto.
@example(x=14.6875, y=8.96875, z=1.0)
def test_a_goto_either_stays_out_of_rock_or_is_refused(x: float, y: float, z: float) -> None:
    from missionctl.vehicles.sim import points_blocked

    grid = _box_map()
    v = _flying(grid)
    start = v.position_m()
    try:
        v.goto((x, y, z))
    except MissionError:
        # Refused only when the straight line really meets the pillar (not a blanket refusal).
        assert _crosses_pillar(start, (x, y)) and v.position_m() == start
        return

    for _ in range(200):
        v.advance(0.1)
        assert not points_blocked(grid, v.position_m())[0]
    assert v.position_m() == pytest.approx((x, y, z))


def test_a_move_over_the_flight_ceiling_is_refused_like_rock() -> None:
    grid = _box_map()  # floor voxel k = 0, its top at 0.25 m
    v = SimVehicle(
        "uav1",
        start_m=(2.0, 2.0, 0.5),
        grid=grid,
        speed_mps=2.0,
        vertical_speed_mps=0.5,
        ceiling_m=2.0,
    )
    v.set_home(), v.arm(), v.set_offboard()
    assert v.takeoff(1.5) is Outcome.RUNNING  # to z = 2.0: under the 2.25 m ceiling
    for _ in range(40):
        v.advance(0.1)
    assert v.is_flying()
    assert v.goto((6.0, 2.0, 2.2)) is Outcome.RUNNING  # level flight just under it
    for _ in range(30):
        v.advance(0.1)
    with pytest.raises(MissionError) as err:
        v.goto((8.0, 2.0, 3.0))
    assert str(err.value) == (
        "agent 'uav1' would fly above the flight ceiling (2 m above the floor; 2.04 m here) at "
        "(6.22, 2.00, 2.29) flying from (6.00, 2.00, 2.20) to (8.00, 2.00, 3.00)"
    )
    # A climb above it is refused when it starts, too.
    low = SimVehicle("uav2", start_m=(2.0, 2.0, 0.5), grid=grid, speed_mps=2.0, ceiling_m=1.0)
    low.arm(), low.set_offboard()
    with pytest.raises(MissionError, match=r"^agent 'uav2' would fly above the flight ceiling"):
        low.takeoff(1.5)
