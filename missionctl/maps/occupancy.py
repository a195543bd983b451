"""Vectorized occupancy of points: which lie in rock or outside a voxel map.

Anything shaped like :class:`missionctl.maps.VoxelMap` will do (:class:`OccupancyGrid`: its
``state`` grid, ``origin_m`` and ``resolution_m``), so that a simulated vehicle or a mission
check need not know how maps are loaded.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import numpy.typing as npt

__all__ = ["OCCUPIED", "OccupancyGrid", "cells_blocked", "points_blocked"]

#: The value of an occupied voxel in ``VoxelMap.state`` (FREE=0, OCCUPIED=1, UNKNOWN=2).
OCCUPIED = 1


class OccupancyGrid(Protocol):
    """The part of a ``VoxelMap`` an occupancy check reads."""

    @property
    def state(self) -> npt.NDArray[np.uint8]: ...

    @property
    def origin_m(self) -> object: ...

    @property
    def resolution_m(self) -> float: ...


def cells_blocked(grid: OccupancyGrid, cells: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    """For each voxel index (N, 3), whether it is occupied or outside the map."""
    shape = np.asarray(grid.state.shape)
    inside = np.all((cells >= 0) & (cells < shape), axis=1)
    blocked = ~inside
    ii = cells[inside]
    blocked[inside] = grid.state[ii[:, 0], ii[:, 1], ii[:, 2]] == OCCUPIED
    return blocked


def points_blocked(grid: OccupancyGrid, points_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """For each point (N, 3), whether it lies in an occupied voxel or outside the map.

    The centre of voxel (i, j, k) is ``origin + (i, j, k) * resolution``, so a point belongs to the
    voxel whose centre is nearest.
    """
    pts = np.atleast_2d(np.asarray(points_m, dtype=float))
    origin = np.asarray(grid.origin_m, dtype=float)
    idx = np.rint((pts - origin) / float(grid.resolution_m)).astype(np.int64)
    return cells_blocked(grid, idx)
