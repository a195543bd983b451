"""Vectorized occupancy checks of points and straight segments against a voxel map.

The simulator only needs the map's ``state`` grid, ``origin_m`` and ``resolution_m``, so it accepts
anything shaped like :class:`missionctl.maps.VoxelMap` (a structural protocol, so that the vehicle
does not depend on how maps are loaded).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap

__all__ = ["OCCUPIED", "OccupancyGrid", "first_above_ceiling", "first_blocked", "points_blocked"]

#: The value of an occupied voxel in ``VoxelMap.state`` (FREE=0, OCCUPIED=1, UNKNOWN=2).
OCCUPIED = 1


class OccupancyGrid(Protocol):
    """The part of a ``VoxelMap`` the simulator reads."""

    @property
    def state(self) -> npt.NDArray[np.uint8]: ...

    @property
    def origin_m(self) -> object: ...

    @property
    def resolution_m(self) -> float: ...


def points_blocked(grid: OccupancyGrid, points_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """For each point (N, 3), whether it lies in an occupied voxel or outside the map.

    The centre of voxel (i, j, k) is ``origin + (i, j, k) * resolution``, so a point belongs to the
    voxel whose centre is nearest.
    """
    pts = np.atleast_2d(np.asarray(points_m, dtype=float))
    origin = np.asarray(grid.origin_m, dtype=float)
    idx = np.rint((pts - origin) / float(grid.resolution_m)).astype(np.int64)
    shape = np.asarray(grid.state.shape)
    inside = np.all((idx >= 0) & (idx < shape), axis=1)
    blocked = ~inside
    ii = idx[inside]
    blocked[inside] = grid.state[ii[:, 0], ii[:, 1], ii[:, 2]] == OCCUPIED
    return blocked


def _samples(
    grid: OccupancyGrid, start_m: npt.ArrayLike, end_m: npt.ArrayLike
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Fractions along a segment every quarter voxel, and the points there (N, 3)."""
    a = np.asarray(start_m, dtype=float)
    b = np.asarray(end_m, dtype=float)
    length = float(np.linalg.norm(b - a))
    n = max(2, int(np.ceil(length / (0.25 * float(grid.resolution_m)))) + 1)
    fractions = np.linspace(0.0, 1.0, n)
    return fractions, a + fractions[:, None] * (b - a)


def first_above_ceiling(
    grid: VoxelMap, start_m: npt.ArrayLike, end_m: npt.ArrayLike, ceiling_m: float | None
) -> float | None:
    """The fraction in [0, 1] where the segment first goes above the flight ceiling, or None.

    Samples every quarter voxel, like :func:`first_blocked`; the ceiling is the voxel rule of
    :mod:`missionctl.maps.ceiling`.
    """
    if ceiling_m is None:
        return None
    from missionctl.maps.ceiling import above_ceiling

    fractions, points = _samples(grid, start_m, end_m)
    hits = np.flatnonzero(above_ceiling(grid, points, ceiling_m))
    return float(fractions[int(hits[0])]) if hits.size else None


def first_blocked(
    grid: OccupancyGrid, start_m: npt.ArrayLike, end_m: npt.ArrayLike
) -> tuple[float, float] | None:
    """Where the segment first enters rock, or None if it is clear.

    Returns ``(blocked, clear)``: the fraction in [0, 1] of the first blocked sample and of the last
    clear sample before it. Samples every quarter voxel, so a segment cannot cut a corner unseen.
    """
    fractions, points = _samples(grid, start_m, end_m)
    hits = np.flatnonzero(points_blocked(grid, points))
    if hits.size == 0:
        return None
    first = int(hits[0])
    return float(fractions[first]), float(fractions[first - 1]) if first > 0 else 0.0
