"""Paths read off a cost-to-go field, simplified by line-of-sight shortcuts that keep clearance.

Shortcut rule (docs/planning.md): the straight segment between two waypoints replaces the voxel
path between them only if every voxel the segment passes through is traversable and has a risk
rate ``k`` no higher than the highest ``k`` on the stretch of voxel path it replaces. So a shortcut
never passes closer to rock, or deeper into unknown space, than the least-cost path already went.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from missionctl.planning.graph import VoxelGraph
from missionctl.spec.model import Vec3

__all__ = ["PlannedPath", "polyline_length_m", "segment_voxels", "simplify"]


@dataclass(frozen=True)
class PlannedPath:
    """A planned path from a start point to a goal point.

    Attributes
    ----------
    waypoints_m : tuple of (x, y, z)
        The simplified path, from the exact start point to the exact goal point [m].
    length_m : float
        Length [m] of the least-cost voxel path (the bid; see docs/planning.md).
    cost : float
        Cost of the least-cost voxel path.
    flown_length_m : float
        Length [m] of the polyline through ``waypoints_m`` (what a vehicle flies).
    """

    waypoints_m: tuple[Vec3, ...]
    length_m: float
    cost: float
    flown_length_m: float


def polyline_length_m(points: npt.ArrayLike) -> float:
    """Length [m] of a polyline given as (N, 3) points."""
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def segment_voxels(
    a_idx: npt.NDArray[np.float64], b_idx: npt.NDArray[np.float64]
) -> npt.NDArray[np.int64]:
    """Every voxel whose closed cube a segment touches, given its ends in voxel coordinates.

    Continuous coordinate ``c`` lies in voxel ``round(c)``; voxel boundaries sit at half-integers.
    The segment is cut where it crosses a boundary on any axis: the midpoint of each piece names
    the voxel it runs through, and each crossing point adds every voxel meeting there, so a
    segment that grazes a voxel's edge or corner counts that voxel too (unlike fixed-step
    sampling, nothing is missed).
    """
    d = b_idx - a_idx
    ts = [np.array([0.0, 1.0])]
    for axis in range(3):
        if d[axis] != 0.0:
            lo, hi = sorted((a_idx[axis], b_idx[axis]))
            bounds = np.arange(np.ceil(lo - 0.5), np.floor(hi - 0.5) + 1) + 0.5
            ts.append((bounds - a_idx[axis]) / d[axis])
    t = np.unique(np.clip(np.concatenate(ts), 0.0, 1.0))
    mid = 0.5 * (t[:-1] + t[1:])
    inner = np.floor(a_idx + mid[:, None] * d + 0.5)
    ends = a_idx + t[:, None] * d + 0.5
    eps = 1e-9
    lo_i, hi_i = np.floor(ends - eps), np.floor(ends + eps)
    corners = [
        np.where(np.array(pick, dtype=bool), hi_i, lo_i)
        for pick in itertools.product((0, 1), repeat=3)
    ]
    cells = np.concatenate([inner, *corners]).astype(np.int64)
    return np.unique(cells, axis=0)


def _turn_points(coords: npt.NDArray[np.int32]) -> npt.NDArray[np.int64]:
    """Positions in a voxel path where its direction changes (plus both ends)."""
    if len(coords) <= 2:
        return np.arange(len(coords))
    step = np.diff(coords.astype(np.int64), axis=0)
    turn = np.flatnonzero(np.any(step[1:] != step[:-1], axis=1)) + 1
    return np.concatenate(([0], turn, [len(coords) - 1]))


def simplify(
    graph: VoxelGraph,
    nodes: npt.NDArray[np.int64],
    start_idx: npt.NDArray[np.float64],
    goal_idx: npt.NDArray[np.float64],
) -> npt.NDArray[np.float64]:
    """Waypoints (continuous voxel coordinates) of a voxel path after clearance-keeping shortcuts.

    ``start_idx`` and ``goal_idx`` are the exact end points (in voxel coordinates) inside the first
    and last voxel of ``nodes``.
    """
    coords = graph.coords[nodes]
    turns = _turn_points(coords)
    # The exact ends come first and last, next to their voxel centres, so that every consecutive
    # pair is a straight stretch of the voxel path (or lies inside one voxel) and is visible.
    keep = np.concatenate(([0], turns, [len(nodes) - 1]))
    pts = np.concatenate((start_idx[None, :], coords[turns].astype(np.float64), goal_idx[None, :]))
    rate = graph.rate[nodes]
    n = len(pts)

    def visible(i: int, j: int) -> bool:
        cells = segment_voxels(pts[i], pts[j])
        found = graph.node_of_index(cells)
        if np.any(found < 0):
            return False
        limit = rate[keep[i] : keep[j] + 1].max()
        return bool(np.all(graph.rate[found] <= limit * (1 + 1e-6) + 1e-9))

    out = [0]
    i = 0
    while i < n - 1:
        if visible(i, n - 1):
            j = n - 1
        else:
            # A visible j by bisection; i + 1 is always visible (a straight voxel-path stretch).
            lo, hi = i + 1, n - 1
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if visible(i, mid):
                    lo = mid
                else:
                    hi = mid
            j = lo
        out.append(j)
        i = j
    res = pts[out]
    # Drop repeated points (an end that sits exactly on its voxel centre).
    same = np.r_[False, np.all(res[1:] == res[:-1], axis=1)]
    res = res[~same]
    return res if len(res) > 1 else pts[[0, -1]]
