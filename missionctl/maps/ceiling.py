"""The flight ceiling: the highest an agent may fly above the floor below it.

Unknown space above a scanned volume (a scan with no roof) is not clearance: nothing says the
roof is not a metre above the walls' top. The ceiling caps flight at a height above the floor,
measured per voxel column from the top face of the highest occupied voxel below:

- a voxel is **under the ceiling** when its own top face is at most ``ceiling_m`` above the top
  of the first occupied voxel below it, in its column (so every point inside it is too);
- a voxel with no occupied voxel below it within ``ceiling_m`` is above the ceiling;
- a point is above the ceiling when its voxel is, so the planner, the bids, the simulator and
  every message use the same rule. The ceiling is thus applied in whole voxels: at 0.5 m, a
  ceiling of 2.8 m lets agents fly up to 2.5 m.

The ceiling of an agent is its own ``ceiling_m``, else the map's (``map.ceiling_m``), else the
map's default (:func:`default_ceiling_m`): the open-top height when the map's free space was
labelled by the open-top rule, and none otherwise.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from missionctl.maps.freespace import floor_within
from missionctl.maps.voxelmap import OCCUPIED, VoxelMap
from missionctl.spec.model import Agent, MapSpec

__all__ = [
    "above_ceiling",
    "ceiling_voxels",
    "ceiling_words",
    "default_ceiling_m",
    "effective_ceiling_m",
    "height_above_floor_m",
    "under_ceiling",
]


def ceiling_voxels(voxel_map: VoxelMap, ceiling_m: float) -> int:
    """How many voxels above the floor voxel are under a ceiling (it counts whole voxels)."""
    return max(0, math.floor(ceiling_m / voxel_map.resolution_m + 1e-9))


def default_ceiling_m(voxel_map: VoxelMap) -> float | None:
    """The map's own ceiling: its open-top height if the open-top rule labelled it, else None."""
    labelling = voxel_map.labelling
    if labelling is not None and labelling.rule == "open-top":
        return labelling.open_top_height_m
    return None


def effective_ceiling_m(
    voxel_map: VoxelMap, map_spec: MapSpec | None = None, agent: Agent | None = None
) -> float | None:
    """The ceiling [m] that applies: the agent's, else the mission map's, else the map's default.

    None means no ceiling.
    """
    if agent is not None and agent.ceiling_m is not None:
        return agent.ceiling_m
    if map_spec is not None and map_spec.ceiling_m is not None:
        return map_spec.ceiling_m
    return default_ceiling_m(voxel_map)


def under_ceiling(voxel_map: VoxelMap, ceiling_m: float | None) -> npt.NDArray[np.bool_]:
    """The read-only boolean grid of voxels under the ceiling (all of them when it is None).

    Computed once per map and ceiling (one shifted OR per voxel of height), then kept.
    """
    n = None if ceiling_m is None else ceiling_voxels(voxel_map, ceiling_m)
    key = f"under_ceiling:{n}"
    grid = voxel_map._cache.get(key)
    if grid is None:
        if n is None:
            grid = np.ones(voxel_map.shape, dtype=bool)
        else:
            grid = floor_within(voxel_map.state == OCCUPIED, n)
        grid.flags.writeable = False
        voxel_map._cache[key] = grid
    return grid


def above_ceiling(
    voxel_map: VoxelMap, points_m: npt.ArrayLike, ceiling_m: float | None
) -> npt.NDArray[np.bool_]:
    """For each point (N, 3), whether it is above the ceiling (False outside the map)."""
    ijk = np.atleast_2d(voxel_map.world_to_index(np.asarray(points_m, dtype=float)))
    out = np.zeros(len(ijk), dtype=bool)
    if ceiling_m is None:
        return out
    inside = voxel_map.index_in_bounds(ijk)
    c = ijk[inside]
    out[inside] = ~under_ceiling(voxel_map, ceiling_m)[c[:, 0], c[:, 1], c[:, 2]]
    return out


def height_above_floor_m(voxel_map: VoxelMap, points_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Height [m] of each point (N, 3) above the top of the first occupied voxel below it.

    ``inf`` where no occupied voxel lies below in the point's column, ``nan`` outside the map.
    A point inside rock gets its height above the rock below that voxel.
    """
    pts = np.atleast_2d(np.asarray(points_m, dtype=float))
    ijk = np.atleast_2d(voxel_map.world_to_index(pts))
    out = np.full(len(pts), np.nan)
    inside = voxel_map.index_in_bounds(ijk)
    if not inside.any():
        return out
    c = ijk[inside]
    nz = voxel_map.shape[2]
    # Each point's column below it, as one (N, nz) gather: rock at depth d below the voxel.
    depth = np.arange(1, nz + 1)
    k_below = c[:, 2:3] - depth[None, :]
    valid = k_below >= 0
    cols = voxel_map.state[c[:, 0:1], c[:, 1:2], np.maximum(k_below, 0)]
    rock = (cols == OCCUPIED) & valid
    has = rock.any(axis=1)
    first = np.argmax(rock, axis=1)  # index into depth of the nearest rock below
    floor_top = voxel_map.origin_m[2] + (c[:, 2] - depth[first] + 0.5) * voxel_map.resolution_m
    heights = np.where(has, pts[inside, 2] - floor_top, np.inf)
    out[inside] = heights
    return out


def ceiling_words(voxel_map: VoxelMap, point_m: npt.ArrayLike, ceiling_m: float | None) -> str:
    """Why a point is above the ceiling, in the words every command uses.

    ``above the flight ceiling (2.5 m above the floor; 3.10 m here)`` or, with no floor below
    within reach, ``above the flight ceiling (2.5 m above the floor; no floor below it)``.
    """
    height = float(height_above_floor_m(voxel_map, point_m)[0])
    if ceiling_m is None:
        limit = "no ceiling"
    else:
        limit = f"{ceiling_m:g} m above the floor"
        whole = ceiling_voxels(voxel_map, ceiling_m) * voxel_map.resolution_m
        if abs(whole - ceiling_m) > 1e-9:
            limit += f", {whole:g} m in whole voxels"
    here = "no floor below it" if math.isinf(height) else f"{height:.2f} m here"
    return f"above the flight ceiling ({limit}; {here})"
