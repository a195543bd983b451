"""Deterministic placement of start and task points in a map: ``missionctl map points``,
examples and experiments.

The reference experiments need "5 starts and 25 inspection points in the cave" on maps nobody
annotated, and a user needs task candidates that are sure to be free. These functions pick them
reproducibly: points in the largest connected free region, with room around them, spread by
farthest-point sampling from a seeded first point.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.ceiling import under_ceiling
from missionctl.maps.risk import clearance_m as _clearance
from missionctl.maps.voxelmap import FREE, OCCUPIED, VoxelMap, count_values
from missionctl.spec.model import Vec3

__all__ = [
    "free_region",
    "largest_free_component",
    "pick_starts",
    "pick_task_points",
    "spread",
]


def _labels(state: npt.NDArray[np.uint8]) -> tuple[npt.NDArray[np.int32], int]:
    from scipy import ndimage

    labels, n = ndimage.label(state == FREE, structure=np.ones((3, 3, 3), dtype=bool))
    if n == 0:
        raise MapError("the map has no free voxel to place points in")
    return labels, int(n)


def largest_free_component(state: npt.NDArray[np.uint8]) -> npt.NDArray[np.bool_]:
    """Mask of the largest 26-connected region of free voxels."""
    labels, n = _labels(state)
    sizes = count_values(labels, n + 1)
    sizes[0] = 0
    return np.asarray(labels == int(np.argmax(sizes)))


def free_region(voxel_map: VoxelMap, near_m: Sequence[Vec3] = ()) -> npt.NDArray[np.bool_]:
    """The 26-connected free regions that hold any of the points ``near_m`` (a mission's
    starts: where its agents can fly), or the largest free region if none of them is free."""
    if not near_m:
        return largest_free_component(voxel_map.state)
    labels, _ = _labels(voxel_map.state)
    ijk = voxel_map.world_to_index(np.asarray(near_m, dtype=float).reshape(-1, 3))
    ijk = ijk[voxel_map.index_in_bounds(ijk)]
    held = np.unique(labels[ijk[:, 0], ijk[:, 1], ijk[:, 2]])
    held = held[held > 0]
    if len(held) == 0:
        return largest_free_component(voxel_map.state)
    return np.isin(labels, held)


def spread(
    points: npt.NDArray[np.float64],
    n: int,
    first: int | None,
    taken: npt.NDArray[np.float64] | None = None,
) -> npt.NDArray[np.int64]:
    """Indices of ``n`` points chosen by farthest-point sampling.

    It starts at index ``first``, or, given points already ``taken`` (a mission's tasks), at the
    point farthest from them; every next point is the one farthest from all chosen and taken.
    """
    d = np.full(len(points), np.inf)
    if taken is not None and len(taken):
        for t in np.asarray(taken, dtype=float).reshape(-1, 3):
            np.minimum(d, np.linalg.norm(points - t, axis=1), out=d)
    chosen: list[int] = []
    if first is None:
        first = int(np.argmax(d))
    for _ in range(n):
        nxt = first if not chosen else int(np.argmax(d))
        chosen.append(nxt)
        np.minimum(d, np.linalg.norm(points - points[nxt], axis=1), out=d)
    return np.asarray(chosen, dtype=np.int64)


def _vecs(points: npt.NDArray[np.float64]) -> list[Vec3]:
    return [(round(float(p[0]), 2), round(float(p[1]), 2), round(float(p[2]), 2)) for p in points]


def pick_task_points(
    voxel_map: VoxelMap,
    n: int,
    *,
    seed: int = 0,
    clearance_m: float = 1.5,
    near_m: Sequence[Vec3] = (),
    ceiling_m: float | None = None,
    taken_m: Sequence[Vec3] = (),
) -> list[Vec3]:
    """``n`` inspection points spread over a free region, each ``clearance_m`` from rock and
    under the flight ceiling ``ceiling_m`` (None: none).

    The region is :func:`free_region` of ``near_m`` (by default the largest free region).
    Clearance is measured from voxel centre to voxel centre, as the risk field measures it. The
    first point is drawn with ``seed`` (or, given points already ``taken_m``, such as a mission's
    tasks, it is the qualifying voxel farthest from them); each next one is the qualifying voxel
    farthest from the points chosen and taken so far, so the points cover the region evenly.

    Raises
    ------
    MapError
        If ``n`` < 1, or fewer than ``n`` voxels qualify.
    """
    if n < 1:
        raise MapError(f"the number of points must be at least 1, got {n}")
    ok = free_region(voxel_map, near_m) & (_clearance(voxel_map) >= clearance_m)
    ok &= under_ceiling(voxel_map, ceiling_m)
    idx = np.argwhere(ok)
    if len(idx) < n:
        where = "the agents' free region" if near_m else "the largest free region"
        raise MapError(
            f"only {len(idx)} voxels of {where} are {clearance_m:g} m or more from rock"
            + ("" if ceiling_m is None else f" under the {ceiling_m:g} m ceiling")
            + f"; need {n} (ask for fewer points or less clearance)"
        )
    pts = voxel_map.index_to_world(idx)
    if taken_m:
        return _vecs(pts[spread(pts, n, None, np.asarray(taken_m, dtype=float))])
    first = int(np.random.default_rng(seed).integers(len(pts)))
    return _vecs(pts[spread(pts, n, first)])


def pick_starts(
    voxel_map: VoxelMap,
    n: int,
    *,
    near_m: Vec3,
    spacing_m: float = 2.0,
    headroom_m: float = 2.5,
    clearance_m: float = 1.0,
) -> list[Vec3]:
    """``n`` take-off points on the floor nearest ``near_m``, at least ``spacing_m`` apart.

    A take-off point is a free voxel just above rock, with ``clearance_m`` from the walls and
    ``headroom_m`` of free space above it (room for the take-off climb).
    """
    state = np.asarray(voxel_map.state)
    res = float(voxel_map.resolution_m)
    free = largest_free_component(state)
    floor = free.copy()
    floor[:, :, 1:] &= state[:, :, :-1] == OCCUPIED
    floor[:, :, 0] = False
    # Headroom: every voxel up to headroom_m above is free too (a cumulative AND along z).
    up = max(1, int(np.ceil(headroom_m / res)))
    for k in range(1, up + 1):
        floor[:, :, :-k] &= free[:, :, k:]
        floor[:, :, -k:] = False
    # Measure wall clearance one voxel up: the floor voxel itself always touches rock.
    lifted = np.zeros_like(floor)
    lifted[:, :, :-1] = _clearance(voxel_map)[:, :, 1:] >= clearance_m
    idx = np.argwhere(floor & lifted)
    if len(idx) < n:
        raise MapError(f"only {len(idx)} take-off points found; need {n}")
    pts = voxel_map.index_to_world(idx)
    order = np.argsort(np.linalg.norm(pts - np.asarray(near_m, dtype=float), axis=1), kind="stable")
    chosen: list[npt.NDArray[np.float64]] = []
    for i in order:
        p = pts[i]
        if all(np.linalg.norm(p - q) >= spacing_m for q in chosen):
            chosen.append(p)
            if len(chosen) == n:
                break
    if len(chosen) < n:
        raise MapError(f"cannot place {n} take-off points {spacing_m} m apart near {near_m}")
    return _vecs(np.asarray(chosen))
