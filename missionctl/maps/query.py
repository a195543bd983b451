"""What the map says about one point: ``missionctl map query MAP X,Y,Z``.

The voxel's state, its clearance to rock, the floor below it and the nearest free point, so that a
user can check a task point before putting it in a mission (the same check ``validate`` makes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from missionctl.maps.ceiling import height_above_floor_m
from missionctl.maps.diagnosis import PointProblem, diagnose, nearest_usable
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap
from missionctl.spec.model import Vec3

__all__ = ["PointQuery", "query_point", "voxel_clearance_m"]

State = Literal["free", "occupied", "unknown", "outside"]
_NAMES: dict[int, State] = {FREE: "free", OCCUPIED: "occupied", UNKNOWN: "unknown"}


@dataclass(frozen=True)
class PointQuery:
    """The map at one point.

    Attributes
    ----------
    point_m : (x, y, z)
        The point asked about [m].
    voxel : (i, j, k) or None
        Index of its voxel; None outside the map.
    state : str
        ``free``, ``occupied``, ``unknown`` or ``outside``.
    clearance_m : float or None
        Distance [m] from the voxel's centre to the nearest occupied voxel's centre, as the risk
        field measures it (0 in rock, ``inf`` in a map without rock); None outside the map.
    floor_z_m : float or None
        Height [m] of the top of the highest rock voxel below the point's voxel, in its column;
        None if there is none, and for a point in rock or outside the map.
    nearest_free_m, nearest_free_distance_m
        The centre of the nearest free voxel (under the ceiling) and its distance [m]; None if
        the map has none.
    ceiling_m : float or None
        The flight ceiling [m above the floor] the point was checked against; None for none.
    problem : PointProblem or None
        Why the point cannot be a start or task (:mod:`missionctl.maps.diagnosis`); None if it can.
    """

    point_m: Vec3
    voxel: tuple[int, int, int] | None
    state: State
    clearance_m: float | None
    floor_z_m: float | None
    nearest_free_m: Vec3 | None
    nearest_free_distance_m: float | None
    ceiling_m: float | None
    problem: PointProblem | None

    @property
    def height_above_floor_m(self) -> float | None:
        """How high [m] the point is above the floor below it; None without a floor."""
        return None if self.floor_z_m is None else self.point_m[2] - self.floor_z_m

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` document; ``null`` for values that do not exist, never infinity."""

        def num(v: float | None) -> float | None:
            return None if v is None or not math.isfinite(v) else round(v, 6)

        def vec(v: Vec3 | None) -> list[float] | None:
            return None if v is None else [round(c, 6) for c in v]

        return {
            "point_m": vec(self.point_m),
            "voxel": None if self.voxel is None else list(self.voxel),
            "state": self.state,
            "clearance_m": num(self.clearance_m),
            "floor_z_m": num(self.floor_z_m),
            "height_above_floor_m": num(self.height_above_floor_m),
            "nearest_free_m": vec(self.nearest_free_m),
            "nearest_free_distance_m": num(self.nearest_free_distance_m),
            "ceiling_m": self.ceiling_m,
            "usable": self.problem is None,
            "problem": None if self.problem is None else self.problem.message(),
        }


def voxel_clearance_m(voxel_map: VoxelMap, index: npt.ArrayLike) -> float:
    """:func:`missionctl.maps.clearance_m` at one voxel, without the whole map's transform.

    Searches a window that doubles until it holds rock within its inscribed radius (so that rock
    outside the window cannot be nearer), or covers the map.
    """
    state = voxel_map.state
    ijk = np.asarray(index, dtype=np.int64).reshape(3)
    shape = np.array(voxel_map.shape)
    reach = 8
    while True:
        lo = np.maximum(ijk - reach, 0)
        hi = np.minimum(ijk + reach + 1, shape)
        hits = np.argwhere(state[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]] == OCCUPIED)
        covers = bool(np.all(lo == 0) and np.all(hi == shape))
        if len(hits):
            d = float(np.min(np.linalg.norm(hits + lo - ijk, axis=1)))
            if d <= reach or covers:
                return d * voxel_map.resolution_m
        elif covers:
            return math.inf
        reach *= 2


def query_point(
    voxel_map: VoxelMap, point_m: Vec3, *, ceiling_m: float | None = None
) -> PointQuery:
    """Everything :class:`PointQuery` holds about ``point_m``, under the flight ceiling
    ``ceiling_m`` [m above the floor] (None: no ceiling)."""
    p = (float(point_m[0]), float(point_m[1]), float(point_m[2]))
    state = voxel_map.state_at(p) if all(math.isfinite(c) for c in p) else -1
    voxel: tuple[int, int, int] | None = None
    clearance = floor = None
    if state >= 0:
        ijk = voxel_map.world_to_index(p)
        voxel = (int(ijk[0]), int(ijk[1]), int(ijk[2]))
        clearance = voxel_clearance_m(voxel_map, ijk)
        height = float(height_above_floor_m(voxel_map, p)[0])
        if state != OCCUPIED and math.isfinite(height):
            floor = p[2] - height
    nearest: Vec3 | None = None
    distance: float | None = None
    if all(math.isfinite(c) for c in p):
        nearest, found = nearest_usable(voxel_map, p, ceiling_m)
        distance = None if nearest is None else found
    return PointQuery(
        point_m=p,
        voxel=voxel,
        state=_NAMES.get(state, "outside"),
        clearance_m=clearance,
        floor_z_m=floor,
        nearest_free_m=nearest,
        nearest_free_distance_m=distance,
        ceiling_m=ceiling_m,
        problem=diagnose(voxel_map, p, ceiling_m=ceiling_m),
    )
