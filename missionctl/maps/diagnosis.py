"""Why a point cannot be a start or a task, in the words every command uses.

``validate``, ``plan``, ``run`` and ``--add-task`` all ask :func:`diagnose_points` and print its
:class:`PointProblem`, so the same bad point gets the same cause and the same sentence
everywhere, for example::

    (9.00, 4.00, 2.00) is inside rock, 1.2 m from free space; nearest free point (9.00, 5.20, 2.00)

A point is usable when it lies in a FREE voxel. The causes, in the order they are tested:

- ``not_finite``: a coordinate is NaN or infinite;
- ``outside``: the point is outside the map's bounds;
- ``rock``: the voxel is OCCUPIED, or it is UNKNOWN and the straight line to the nearest free
  voxel crosses rock. A mesh's surface is rock one voxel thick; what lies behind it (the inside
  of a pillar, the rock mass beyond a drift's wall) is never observed, so it is UNKNOWN in the
  map, but it is rock all the same;
- ``unknown``: UNKNOWN space that free space looks into, such as the space above an open-top scan
  or beyond an open drift end. The planner may pass through the first metre of it, but nobody
  has seen it, so no start or task may be put there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap, format_point
from missionctl.spec.model import Vec3

__all__ = ["Cause", "PointProblem", "diagnose", "diagnose_points"]

Cause = Literal["not_finite", "outside", "rock", "unknown"]


@dataclass(frozen=True)
class PointProblem:
    """Why ``point_m`` cannot be used, and the free point nearest to it.

    ``nearest_free_m`` and ``distance_m`` are None when the map has no free voxel (or the point
    is not finite); ``bounds_m`` is set for a point outside the map.
    """

    point_m: Vec3
    cause: Cause
    nearest_free_m: Vec3 | None = None
    distance_m: float | None = None
    bounds_m: tuple[Vec3, Vec3] | None = None

    @property
    def what(self) -> str:
        """The cause as words: ``inside rock``, ``in unknown space``, ..."""
        if self.cause == "not_finite":
            return "not a finite point"
        if self.cause == "outside":
            if self.bounds_m is None:
                return "outside the map"
            lo, hi = self.bounds_m
            return f"outside the map (bounds {format_point(lo)} to {format_point(hi)})"
        return "inside rock" if self.cause == "rock" else "in unknown space"

    def message(self) -> str:
        """The one sentence every command prints: the point, the cause, the nearest free point."""
        head = f"{format_point(self.point_m)} is {self.what}"
        if self.cause == "not_finite":
            return head
        if self.nearest_free_m is None or self.distance_m is None:
            return f"{head}; the map has no free space"
        return (
            f"{head}, {self.distance_m:.1f} m from free space; "
            f"nearest free point {format_point(self.nearest_free_m)}"
        )

    def __str__(self) -> str:
        return self.message()


def _vec(p: npt.ArrayLike) -> Vec3:
    a = np.asarray(p, dtype=float).reshape(3)
    return (float(a[0]), float(a[1]), float(a[2]))


def _crosses_rock(voxel_map: VoxelMap, a: npt.NDArray[np.float64], b: Vec3) -> bool:
    """Whether the straight segment a-b passes through an occupied voxel (sampled at a quarter
    voxel, so it cannot step over a surface one voxel thick)."""
    seg = np.asarray(b, dtype=float) - a
    n = max(2, int(np.ceil(np.linalg.norm(seg) / (0.25 * voxel_map.resolution_m))) + 1)
    samples = a + np.linspace(0.0, 1.0, n)[:, None] * seg
    return bool(np.any(voxel_map.states_at(samples) == OCCUPIED))


def diagnose_points(voxel_map: VoxelMap, points_m: npt.ArrayLike) -> list[PointProblem | None]:
    """For each point of (N, 3), None if it lies in free space, else its :class:`PointProblem`.

    Free points cost one vectorized lookup; only bad points are measured against free space.
    """
    pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
    states = voxel_map.states_at(pts)
    finite = np.all(np.isfinite(pts), axis=1)
    out: list[PointProblem | None] = [None] * len(pts)
    for i in np.flatnonzero((states != FREE) | ~finite).tolist():
        p = pts[i]
        if not finite[i]:
            out[i] = PointProblem(_vec(p), "not_finite")
            continue
        state = int(states[i])
        try:
            centre, dist = voxel_map.nearest_free(p)
            nearest: Vec3 | None = _vec(centre)
        except MapError:  # no free voxel at all
            nearest, dist = None, float("nan")
        cause: Cause
        if state < 0:
            cause = "outside"
        elif state == OCCUPIED:
            cause = "rock"
        else:
            assert state == UNKNOWN
            seen = nearest is not None and not _crosses_rock(voxel_map, p, nearest)
            cause = "unknown" if seen else "rock"
        out[i] = PointProblem(
            _vec(p),
            cause,
            nearest,
            None if nearest is None else dist,
            (_vec(voxel_map.bounds_min_m), _vec(voxel_map.bounds_max_m))
            if cause == "outside"
            else None,
        )
    return out


def diagnose(voxel_map: VoxelMap, point_m: npt.ArrayLike) -> PointProblem | None:
    """None if the point lies in free space, else why it cannot be used (see the module)."""
    return diagnose_points(voxel_map, np.reshape(np.asarray(point_m, dtype=float), (1, 3)))[0]
