"""``GET /api/map``: the mine from above, as a web page draws it (see :class:`MapView`)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap
from missionctl.service.models import MapSlice, MapView
from missionctl.spec.model import Vec3

__all__ = ["MapSlicer", "map_view"]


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

    return MapView(
        resolution_m=res,
        bounds_min_m=_vec(grid.bounds_min_m),
        bounds_max_m=_vec(grid.bounds_max_m),
        shape=list(grid.shape),
        top=top.T.astype(int).tolist(),
        floor_m=_rows(floor),
        height_m=_rows(ceiling),
        agents_home_m={name: list(p) for name, p in homes_m.items()},
    )


def _rows(a: np.ndarray) -> list[list[float | None]]:
    """An (nx, ny) array as ny rows of nx values, NaN as None."""
    rounded = np.round(a.T, 3)
    return [[None if np.isnan(v) else float(v) for v in row] for row in rounded]


class MapSlicer:
    """``GET /api/map/slice``: ``grid`` cut at a height, each layer computed once."""

    def __init__(self, grid: VoxelMap) -> None:
        self.grid = grid
        self._cache: dict[int, MapSlice] = {}

    def layer_of(self, z_m: float) -> int | None:
        """The voxel layer holding height ``z_m``, or None outside the map."""
        k = int(np.floor((z_m - float(self.grid.bounds_min_m[2])) / self.grid.resolution_m))
        return k if 0 <= k < self.grid.shape[2] else None

    def __call__(self, layer: int) -> MapSlice:
        if layer not in self._cache:
            self._cache[layer] = self._cut(layer)
        return self._cache[layer]

    def _cut(self, k: int) -> MapSlice:
        grid = self.grid
        at = grid.state[:, :, k]
        # The free run through layer k: from one above the highest non-free voxel under it (or
        # the map's bottom) to one under the lowest non-free voxel over it (or the map's top).
        below = grid.state[:, :, : k + 1] != FREE
        highest_below = k - np.argmax(below[:, :, ::-1], axis=2)
        bottom = np.where(below.any(axis=2), highest_below + 1, 0)
        above = grid.state[:, :, k:] != FREE
        lowest_above = k + np.argmax(above, axis=2)
        top = np.where(above.any(axis=2), lowest_above - 1, grid.shape[2] - 1)
        z0, res = float(grid.origin_m[2]), grid.resolution_m
        free = at == FREE
        return MapSlice(
            z_m=round(z0 + k * res, 3),
            layer=k,
            top=at.T.astype(int).tolist(),
            floor_m=_rows(np.where(free, z0 + bottom * res, np.nan)),
            ceiling_m=_rows(np.where(free, z0 + top * res, np.nan)),
        )
