"""Paths read off a cost-to-go field, simplified by line-of-sight shortcuts that keep clearance.

Shortcut rule (docs/planning.md): the straight segment between two waypoints replaces the voxel
path between them only if every voxel the segment passes through is traversable and has a risk
rate ``k`` no higher than the highest ``k`` on the stretch of voxel path it replaces. So a shortcut
never passes closer to rock, or deeper into unknown space, than the least-cost path already went.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from missionctl.planning.graph import VoxelGraph
from missionctl.spec.model import Vec3

__all__ = ["PlannedPath", "polyline_length_m", "segment_pieces", "segment_voxels", "simplify"]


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


_ENDS = np.array([0.0, 1.0])
_CORNERS = np.array(list(itertools.product((0, 1), repeat=3)), dtype=np.float64)


def segment_pieces(
    a_idx: npt.NDArray[np.float64], b_idx: npt.NDArray[np.float64], *, ends: bool = True
) -> tuple[
    npt.NDArray[np.float64], npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]
]:
    """The exact voxel traversal of a segment, given its ends in voxel coordinates.

    Continuous coordinate ``c`` lies in voxel ``round(c)``; voxel boundaries sit at half-integers.
    The segment is cut where it crosses a boundary on any axis. Returns ``(t, inner, at, cells)``:
    the cut fractions ``t`` in [0, 1] (sorted, with both ends), the voxel ``inner[i]`` that piece
    ``t[i]..t[i+1]`` runs through, and for every point where the segment meets an edge or a
    corner (two or three axes at once) its fraction ``at[k]`` and every voxel meeting there
    (``cells``, one row per voxel, ``at`` repeated). With ``ends``, an end lying on a face also
    adds the voxels on both sides of it.
    """
    d = b_idx - a_idx
    parts = [_ENDS]
    # Per-axis bounds as Python floats: this runs for every shortcut tested, and small numpy
    # calls cost more than the arithmetic.
    for axis in range(3):
        a, b = float(a_idx[axis]), float(b_idx[axis])
        if a != b:
            lo, hi = (a, b) if a < b else (b, a)
            first, last = math.ceil(lo - 0.5), math.floor(hi - 0.5)
            if last >= first:
                parts.append((np.arange(first, last + 1) + (0.5 - a)) / (b - a))
    t = np.sort(np.concatenate(parts)) if len(parts) > 1 else _ENDS
    inner = np.floor(a_idx + (0.5 * (t[:-1] + t[1:]))[:, None] * d + 0.5).astype(np.int64)
    points = a_idx + t[:, None] * d + 0.5
    eps = 1e-9
    low = np.floor(points - eps)
    span = np.floor(points + eps) - low  # 1 on axes where the point sits on a boundary, else 0
    # A crossing of one face inside the segment only adds the cells on either side, which the
    # pieces already name; only points on an edge or corner (two or three axes at once) add more.
    # The segment's two ends have a piece on one side only: on a face they count both sides.
    on = span.sum(axis=1)
    multi = on >= 2
    if ends:
        multi[[0, -1]] = on[[0, -1]] >= 1
    else:
        multi[[0, -1]] = False
    if not multi.any():
        return t, inner, np.zeros(0), np.zeros((0, 3), dtype=np.int64)
    low, span = low[multi], span[multi]
    cells = (low[:, None, :] + _CORNERS[None, :, :] * span[:, None, :]).reshape(-1, 3)
    at = np.repeat(t[multi], len(_CORNERS))
    return t, inner, at, cells.astype(np.int64)


def segment_voxels(
    a_idx: npt.NDArray[np.float64], b_idx: npt.NDArray[np.float64]
) -> npt.NDArray[np.int64]:
    """Every voxel whose closed cube a segment touches, given its ends in voxel coordinates.

    The voxels of :func:`segment_pieces`: the pieces' and, at edges and corners, every voxel
    meeting there, so a segment that grazes a voxel's edge or corner counts that voxel too
    (unlike fixed-step sampling, nothing is missed). Cells may repeat.
    """
    _, inner, _, cells = segment_pieces(a_idx, b_idx)
    return np.concatenate([inner, cells]) if len(cells) else inner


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

    grid, lo = graph.rate_grid()

    def visible(i: int, j: int) -> bool:
        # Both ends lie in node voxels, so the segment stays in the node box grown by one voxel
        # (grazing its faces at most), which is how far the rate grid reaches.
        cells = segment_voxels(pts[i], pts[j]) - lo
        limit = rate[keep[i] : keep[j] + 1].max()
        # Off-node voxels hold inf, so this also rejects rock and untraversable unknown.
        worst = grid[cells[:, 0], cells[:, 1], cells[:, 2]].max()
        return bool(worst <= limit * (1 + 1e-6) + 1e-9)

    out = [0]
    i = 0
    while i < n - 1:
        if i == 0 and visible(0, n - 1):  # a straight shot: one test
            out.append(n - 1)
            break
        # Gallop out from i (i + 1 is always visible: a straight voxel-path stretch), then
        # bisect between the last visible and the first hidden waypoint.
        good, step = i + 1, 1
        while good + step < n - 1 and visible(i, good + step):
            good += step
            step *= 2
        bad = min(good + step, n - 1)
        while bad - good > 1:
            mid = (good + bad) // 2
            if visible(i, mid):
                good = mid
            else:
                bad = mid
        out.append(good)
        i = good
    res = pts[out]
    # Drop repeated points (an end that sits exactly on its voxel centre).
    same = np.r_[False, np.all(res[1:] == res[:-1], axis=1)]
    res = res[~same]
    return res if len(res) > 1 else pts[[0, -1]]
