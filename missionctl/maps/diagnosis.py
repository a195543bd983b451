"""Why a point cannot be a start or a task, in the words every command uses.

``validate``, ``plan``, ``run`` and ``--add-task`` all ask :func:`diagnose_points` and print its
:class:`PointProblem`, so the same bad point gets the same cause and the same sentence
everywhere, for example::

    (9.00, 4.00, 2.00) is inside rock, 1.2 m from free space; nearest free point (9.00, 5.20, 2.00)

A point is usable when it lies in a FREE voxel under its flight ceiling. The causes, in the
order they are tested:

- ``not_finite``: a coordinate is NaN or infinite;
- ``outside``: the point is outside the map's bounds;
- ``rock``: the voxel is OCCUPIED, or it is UNKNOWN and the straight line to the nearest free
  voxel crosses rock. A mesh's surface is rock one voxel thick; what lies behind it (the inside
  of a pillar, the rock mass beyond a drift's wall) is never observed, so it is UNKNOWN in the
  map, but it is rock all the same;
- ``ceiling``: the voxel is above the flight ceiling that applies to the point
  (:mod:`missionctl.maps.ceiling`), free or not;
- ``unknown``: UNKNOWN space that free space looks into, such as the space above an open-top scan
  or beyond an open drift end. The planner may pass through the first metre of it, but nobody
  has seen it, so no start or task may be put there.

Under a ceiling, "free space" is the free space under it: the distance and the nearest free point
are those of the nearest free voxel under the ceiling.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.ceiling import above_ceiling, ceiling_voxels, ceiling_words, under_ceiling
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap, format_point
from missionctl.spec.model import Vec3

__all__ = [
    "Cause",
    "Ceilings",
    "PointProblem",
    "diagnose",
    "diagnose_points",
    "nearest_usable",
]

Cause = Literal["not_finite", "outside", "rock", "ceiling", "unknown"]

#: A flight ceiling [m above the floor] per point, one for all, or None for none.
Ceilings = float | None | Sequence[float | None]


@dataclass(frozen=True)
class PointProblem:
    """Why ``point_m`` cannot be used, and the free point nearest to it.

    ``nearest_free_m`` and ``distance_m`` are None when the map has no free voxel (or the point
    is not finite); ``bounds_m`` is set for a point outside the map, and ``ceiling`` holds
    :func:`~missionctl.maps.ceiling.ceiling_words` for a point above the ceiling.
    """

    point_m: Vec3
    cause: Cause
    nearest_free_m: Vec3 | None = None
    distance_m: float | None = None
    bounds_m: tuple[Vec3, Vec3] | None = None
    ceiling: str | None = None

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
        if self.cause == "ceiling":
            return self.ceiling or "above the flight ceiling"
        return "inside rock" if self.cause == "rock" else "in unknown space"

    def message(self) -> str:
        """The one sentence every command prints: the point, the cause, the nearest free point."""
        head = f"{format_point(self.point_m)} is {self.what}"
        if self.cause == "not_finite":
            return head
        if self.nearest_free_m is None or self.distance_m is None:
            return f"{head}; the map has no free space" + (
                " under the flight ceiling" if self.cause == "ceiling" else ""
            )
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


def nearest_usable(
    voxel_map: VoxelMap, point: npt.ArrayLike, ceiling_m: float | None
) -> tuple[Vec3 | None, float]:
    """The centre of the free voxel under the ceiling nearest to ``point``, and its distance
    [m]; (None, nan) if there is none. The KD-tree behind it is built once per map and ceiling.
    """
    if ceiling_m is None:
        try:
            centre, dist = voxel_map.nearest_free(point)
        except MapError:  # no free voxel at all
            return None, float("nan")
        return _vec(centre), dist
    from scipy.spatial import cKDTree

    key = f"usable_tree:{ceiling_voxels(voxel_map, ceiling_m)}"
    cache: dict[str, Any] = voxel_map._cache
    tree = cache.get(key)
    if tree is None:
        usable = (voxel_map.state == FREE) & under_ceiling(voxel_map, ceiling_m)
        tree = cKDTree(voxel_map.index_to_world(np.argwhere(usable)))
        cache[key] = tree
    if tree.n == 0:
        return None, float("nan")
    dist, i = tree.query(np.asarray(point, dtype=float).reshape(3))
    return _vec(tree.data[int(i)]), float(dist)


def _ceilings(ceiling_m: Ceilings, n: int) -> list[float | None]:
    if ceiling_m is None or isinstance(ceiling_m, int | float):
        return [None if ceiling_m is None else float(ceiling_m)] * n
    out = list(ceiling_m)
    if len(out) != n:
        raise ValueError(f"{len(out)} ceilings for {n} points")
    return out


def diagnose_points(
    voxel_map: VoxelMap, points_m: npt.ArrayLike, *, ceiling_m: Ceilings = None
) -> list[PointProblem | None]:
    """For each point of (N, 3), None if it can be a start or task, else its
    :class:`PointProblem`.

    ``ceiling_m`` is the flight ceiling [m above the floor] of every point, or one per point
    (a task's is the highest among the agents that can do it); None for no ceiling. Good points
    cost one vectorized lookup; only bad points are measured against free space.
    """
    pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
    ceilings = _ceilings(ceiling_m, len(pts))
    states = voxel_map.states_at(pts)
    finite = np.all(np.isfinite(pts), axis=1)
    high = np.zeros(len(pts), dtype=bool)
    for c in {c for c in ceilings if c is not None}:
        mine = np.array([x == c for x in ceilings])
        high[mine] = above_ceiling(voxel_map, pts[mine], c)
    out: list[PointProblem | None] = [None] * len(pts)
    for i in np.flatnonzero((states != FREE) | ~finite | high).tolist():
        p = pts[i]
        if not finite[i]:
            out[i] = PointProblem(_vec(p), "not_finite")
            continue
        state = int(states[i])
        cause: Cause
        if state < 0:
            cause = "outside"
        elif state == OCCUPIED or (state == UNKNOWN and _behind_rock(voxel_map, p)):
            cause = "rock"
        elif high[i]:
            cause = "ceiling"
        else:
            cause = "unknown"
        nearest, dist = nearest_usable(voxel_map, p, ceilings[i])
        out[i] = PointProblem(
            _vec(p),
            cause,
            nearest,
            None if nearest is None else dist,
            (_vec(voxel_map.bounds_min_m), _vec(voxel_map.bounds_max_m))
            if cause == "outside"
            else None,
            ceiling_words(voxel_map, p, ceilings[i]) if cause == "ceiling" else None,
        )
    return out


def _behind_rock(voxel_map: VoxelMap, point: npt.NDArray[np.float64]) -> bool:
    """Whether an unknown point is hidden from free space by rock: the straight line to the
    nearest free voxel crosses an occupied one (with no free voxel at all, it is rock too)."""
    try:
        centre, _ = voxel_map.nearest_free(point)
    except MapError:
        return True
    return _crosses_rock(voxel_map, point, _vec(centre))


def diagnose(
    voxel_map: VoxelMap, point_m: npt.ArrayLike, *, ceiling_m: float | None = None
) -> PointProblem | None:
    """None if the point can be a start or task, else why not (see the module)."""
    p = np.reshape(np.asarray(point_m, dtype=float), (1, 3))
    return diagnose_points(voxel_map, p, ceiling_m=ceiling_m)[0]
