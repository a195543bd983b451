"""``GET /api/map``: the mine from above, as a web page draws it (see :class:`MapView`)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap
from missionctl.service.models import MapView
from missionctl.spec.model import Vec3

__all__ = ["map_view"]


def _vec(a: np.ndarray) -> list[float]:
    return [float(a[0]), float(a[1]), float(a[2])]


def map_view(grid: VoxelMap, homes_m: Mapping[str, Vec3]) -> MapView:
    """Per (x, y) column of ``grid``: its code from above, and its lowest and highest free z.

    Vectorized over the columns; rows are y (``ny`` of them), columns x, as an image is drawn.
    """
    state = grid.state  # (nx, ny, nz)
    free = state == FREE
    any_free = free.any(axis=2)
    top = np.where(any_free, FREE, np.where((state == UNKNOWN).any(axis=2), UNKNOWN, OCCUPIED))
    nz = state.shape[2]
    z0 = float(grid.origin_m[2])
    res = grid.resolution_m
    lowest = np.argmax(free, axis=2)
    highest = nz - 1 - np.argmax(free[:, :, ::-1], axis=2)
    floor = np.where(any_free, z0 + lowest * res, np.nan)
    ceiling = np.where(any_free, z0 + highest * res, np.nan)

    def rows(a: np.ndarray) -> list[list[float | None]]:
        rounded = np.round(a.T, 3)
        return [[None if np.isnan(v) else float(v) for v in row] for row in rounded]

    return MapView(
        resolution_m=res,
        bounds_min_m=_vec(grid.bounds_min_m),
        bounds_max_m=_vec(grid.bounds_max_m),
        shape=list(grid.shape),
        top=top.T.astype(int).tolist(),
        floor_m=rows(floor),
        height_m=rows(ceiling),
        agents_home_m={name: list(p) for name, p in homes_m.items()},
    )
