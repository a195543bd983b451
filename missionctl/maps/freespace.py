"""Free-space labelling: flood fill from seed points, bounded by the occupied surface voxels.

Scanned and Gazebo meshes are open: they have holes and entrances, and a plain flood fill from a
point inside leaks out of any opening into the whole bounding box. Two things stop the leak:

1. **Close small gaps.** A morphological closing of the occupied voxels (``gap_voxels``
   dilations, then as many erosions) shuts holes up to ``2 * gap_voxels`` voxels wide without
   moving the walls, so narrow drifts stay open. Closing also fills concave edges and corners
   inside; the fill grows back into those (only into voxels the closing added, so it plugs a
   hole but never passes it).
2. **Stay enclosed.** The fill is limited to voxels that see rock along all six axis directions
   (+x, -x, +y, -y, +z, -z) by default. Open air outside the mine, or beyond an entrance, fails
   that test, so an open entrance ends the fill instead of leaking out of it. The price: the
   stretch of a straight drift that looks out of its open portal is left unknown. With
   ``enclosed_directions=5`` it is kept, at the risk of leaking along a mesh's outer surface.

Everything the fill does not reach, and is not occupied, is UNKNOWN.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap, format_point

__all__ = ["enclosed", "label_free_space"]

BoolGrid = npt.NDArray[np.bool_]


def enclosed(occupied: BoolGrid, min_directions: int = 6) -> BoolGrid:
    """Voxels that see an occupied voxel along at least ``min_directions`` of the six axis rays.

    Five of six lets a straight drift with an open portal count as enclosed (it sees out of one
    end), but air next to a mesh's outer surface can pass that test too, and leak.
    """
    seen = np.zeros(occupied.shape, dtype=np.uint8)
    for axis in range(3):
        seen += np.logical_or.accumulate(occupied, axis=axis)
        seen += np.flip(
            np.logical_or.accumulate(np.flip(occupied, axis=axis), axis=axis), axis=axis
        )
    return seen >= min_directions


def _seed_voxel(
    space: BoolGrid, occupied: BoolGrid, vm: VoxelMap, seed: Sequence[float], reach: int
) -> tuple[int, int, int]:
    """The voxel of the fill space a seed starts from (the nearest within ``reach`` voxels)."""
    ijk = vm.world_to_index(seed)
    if not vm.index_in_bounds(ijk):
        raise MapError(
            f"free-space seed {format_point(seed)} is outside the map (bounds "
            f"{format_point(vm.bounds_min_m)} to {format_point(vm.bounds_max_m)})"
        )
    i, j, k = (int(v) for v in ijk)
    if occupied[i, j, k]:
        raise MapError(
            f"free-space seed {format_point(seed)} is inside rock (occupied voxel [{i}, {j}, {k}])"
        )
    lo = np.maximum(ijk - reach, 0)
    hi = np.minimum(ijk + reach + 1, space.shape)
    window = space[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    hits = np.argwhere(window)
    if len(hits) == 0:
        raise MapError(
            f"free-space seed {format_point(seed)} is not enclosed by the map's surfaces "
            "(it is outside the mine, or in a gap narrower than the gap closing)"
        )
    best = hits[np.argmin(np.linalg.norm(hits + lo - ijk, axis=1))] + lo
    return int(best[0]), int(best[1]), int(best[2])


def label_free_space(
    occupied: BoolGrid,
    *,
    origin_m: npt.ArrayLike,
    resolution_m: float,
    seeds_m: Sequence[Sequence[float]] = (),
    gap_voxels: int = 1,
    enclosed_directions: int = 6,
) -> VoxelMap:
    """A :class:`VoxelMap` whose free space is the fill from the seeds (see module docstring).

    Parameters
    ----------
    occupied : bool ndarray (nx, ny, nz)
        Surface (or solid) voxels.
    origin_m, resolution_m
        The grid's placement, as in :class:`VoxelMap`.
    seeds_m : sequence of (x, y, z)
        Points in open space. With none, the largest enclosed open region is taken.
    gap_voxels : int
        Closing radius before the fill, in voxels: shuts holes up to twice that wide.
    enclosed_directions : int
        Of the six axis rays from a voxel, how many must meet rock for the fill to enter it.

    Raises
    ------
    MapError
        If a seed is outside the map, inside rock, or not in enclosed open space.
    """
    from scipy import ndimage

    vm = VoxelMap(
        np.where(occupied, OCCUPIED, UNKNOWN), origin_m=origin_m, resolution_m=resolution_m
    )
    closed = occupied
    if gap_voxels > 0:
        # A closing (dilate, then erode) fills holes up to 2 * gap_voxels wide but, unlike a plain
        # dilation, leaves the walls where they are, so narrow drifts stay open.
        # The full 3x3x3 cube, not the 6-neighbour cross: a cross-shaped closing cannot shut
        # even a one-voxel hole in a one-voxel-thin surface.
        structure = np.ones((3, 3, 3), dtype=bool)
        padded = np.pad(occupied, gap_voxels + 1)
        shut = ndimage.binary_closing(padded, structure, iterations=gap_voxels)
        inner = tuple(slice(gap_voxels + 1, -(gap_voxels + 1)) for _ in range(3))
        closed = occupied | shut[inner]
    space = ~closed & enclosed(closed, enclosed_directions)
    labels, n = ndimage.label(space)
    if seeds_m:
        chosen = {int(labels[_seed_voxel(space, occupied, vm, s, gap_voxels + 1)]) for s in seeds_m}
    elif n:
        sizes = np.bincount(labels.reshape(-1))
        sizes[0] = 0
        chosen = {int(np.argmax(sizes))}
    else:
        chosen = set()
    fill = np.isin(labels, sorted(chosen)) if chosen else np.zeros(occupied.shape, dtype=bool)
    if gap_voxels > 0 and fill.any():
        # Closing also fills concave corners and edges inside the mine; give those back to the
        # fill, growing only into voxels the closing added (3 * gap_voxels steps reach a corner
        # of three walls; a closed hole is plugged, never passed).
        added = closed & ~occupied
        fill = ndimage.binary_dilation(fill, iterations=3 * gap_voxels, mask=added | fill)
    state = np.full(occupied.shape, UNKNOWN, dtype=np.uint8)
    state[fill] = FREE
    state[occupied] = OCCUPIED
    return VoxelMap(state, origin_m=origin_m, resolution_m=resolution_m)
