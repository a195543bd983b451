"""``GET /api/map`` and ``GET /api/map/slice``: the mine from above and cut at a height,
checked against the voxels themselves, column by column."""

from __future__ import annotations

import numpy as np

from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap
from missionctl.service.mapview import MapSlicer
from tests.service.conftest import MakeServed, api_client


def _two_levels() -> VoxelMap:
    """4 x 3 columns, 8 layers: rock, a lower drift (layers 1-2), rock, an upper drift (4-6)
    over part of it, unknown at the top of one column."""
    state = np.full((4, 3, 8), OCCUPIED, np.uint8)
    state[:, :, 1:3] = FREE
    state[1:3, :, 4:7] = FREE
    state[3, 2, 7] = UNKNOWN
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=1.0)


def _run_by_hand(grid: VoxelMap, i: int, j: int, k: int) -> tuple[float | None, float | None]:
    """The lowest and highest z of the free run through voxel (i, j, k), walking the column."""
    if grid.state[i, j, k] != FREE:
        return None, None
    low = high = k
    while low > 0 and grid.state[i, j, low - 1] == FREE:
        low -= 1
    while high < grid.shape[2] - 1 and grid.state[i, j, high + 1] == FREE:
        high += 1
    z0, res = float(grid.origin_m[2]), grid.resolution_m
    return z0 + low * res, z0 + high * res


def test_a_slice_is_the_layer_and_the_floor_of_its_level() -> None:
    grid = _two_levels()
    slicer = MapSlicer(grid)
    for z_m in (-0.5, 1.2, 2.0, 4.6, 7.4):
        k = slicer.layer_of(z_m)
        assert k == int(np.floor(z_m + 0.5))
        cut = slicer(k)
        assert cut.layer == k and cut.z_m == k
        for i in range(4):
            for j in range(3):
                assert cut.top[j][i] == grid.state[i, j, k]
                assert (cut.floor_m[j][i], cut.ceiling_m[j][i]) == _run_by_hand(grid, i, j, k)
    assert slicer(5).floor_m[0][1] == 4.0  # the upper drift's floor, not the lower one's
    assert slicer(5).ceiling_m[0][1] == 6.0
    assert (slicer(2).floor_m[0][1], slicer(2).ceiling_m[0][1]) == (1.0, 2.0)
    assert slicer.layer_of(-0.6) is None and slicer.layer_of(7.5) is None


def test_the_api_serves_slices_of_the_field_demo(make_served: MakeServed) -> None:
    served = make_served()
    with api_client(served) as client:
        whole = client.get("/api/map").json()
        cut = client.get("/api/map/slice", params={"z_m": 2.0}).json()
        low = client.get("/api/map/slice", params={"z_m": 0.0}).json()
        above = client.get("/api/map/slice", params={"z_m": 40.0})
    grid = served.run.grid
    k = int(np.floor((2.0 - grid.bounds_min_m[2]) / grid.resolution_m))
    assert cut["layer"] == k and cut["z_m"] == 2.0
    assert np.array_equal(np.array(cut["top"]), grid.state[:, :, k].T)
    free = np.array(cut["top"]) == FREE
    floors = np.array([[np.nan if v is None else v for v in row] for row in cut["floor_m"]])
    assert np.array_equal(np.isnan(floors), ~free)
    # One level: the slice's floor is the floor seen from above.
    whole_floor = np.array([[np.nan if v is None else v for v in r] for r in whole["floor_m"]])
    assert np.array_equal(floors[free], whole_floor[free])
    assert {v for row in low["top"] for v in row} == {OCCUPIED}  # under the floor
    assert above.status_code == 422
    assert above.json()["detail"] == "z_m: 40 is outside the map's heights (-0.25 to 7.75 m)"
