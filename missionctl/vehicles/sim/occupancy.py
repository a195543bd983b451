"""Vectorized occupancy checks of points and straight segments against a voxel map.

The simulator only needs the map's ``state`` grid, ``origin_m`` and ``resolution_m``, so it accepts
anything shaped like :class:`missionctl.maps.VoxelMap` (a structural protocol, so that the vehicle
does not depend on how maps are loaded).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from missionctl.maps.occupancy import OCCUPIED, OccupancyGrid, cells_blocked, points_blocked
from missionctl.planning.path import segment_pieces

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap

__all__ = ["OCCUPIED", "OccupancyGrid", "first_above_ceiling", "first_blocked", "points_blocked"]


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
    """Where the segment first enters rock (or leaves the map), or None if it is clear.

    Returns ``(blocked, clear)``: the fraction in [0, 1] where it first meets a blocked voxel,
    and the fraction up to which it is clear (the same point, the face it meets). The check is
    the exact voxel traversal of :func:`missionctl.planning.path.segment_pieces`: every voxel the
    segment runs through, and every voxel at an edge or corner it passes exactly, so it cannot
    cut a corner unseen. A segment lying in a voxel face counts the voxels on both sides. The
    voxel the segment starts in is the vehicle's own: it is not checked here.
    """
    origin = np.asarray(grid.origin_m, dtype=float)
    res = float(grid.resolution_m)
    a = (np.asarray(start_m, dtype=float) - origin) / res
    b = (np.asarray(end_m, dtype=float) - origin) / res
    if np.array_equal(a, b):
        return None
    # Most segments cross open space: no blocked voxel in the box around them, nothing to trace.
    lo = np.floor(np.minimum(a, b) + 0.5).astype(np.int64) - 1
    hi = np.floor(np.maximum(a, b) + 0.5).astype(np.int64) + 2
    if (lo >= 0).all() and (hi <= np.asarray(grid.state.shape)).all():
        box = grid.state[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        if not (box == OCCUPIED).any():
            return None
    t, inner, at, cells = segment_pieces(a, b, ends=False)
    starts = t[:-1]
    # Lying in a face (constant on an axis, exactly between two voxels): both sides count.
    for axis in np.flatnonzero((a == b) & (np.abs(a - np.floor(a) - 0.5) < 1e-12)):
        other = inner.copy()
        other[:, axis] -= 1
        inner, starts = np.concatenate([inner, other]), np.concatenate([starts, starts])
    hits = [starts[cells_blocked(grid, inner)], at[cells_blocked(grid, cells)] if len(at) else at]
    found = np.concatenate(hits)
    if found.size == 0:
        return None
    first = float(found.min())
    # Stop a micrometre short of the face, so that the point is in the clear voxel whichever way
    # a point on the face would be rounded.
    clear = max(0.0, first - 1e-6 / max(float(np.linalg.norm(b - a)) * res, 1e-12))
    return first, clear
