"""Free-space rules: which open voxels of a scan may be labelled free, before the fill from seeds.

Scanned and Gazebo meshes are open: they have holes and entrances, often no roof, and a plain
flood fill from a point inside leaks out of any opening into the whole bounding box. Three
things stop the leak (docs/planning.md, "Free space"):

1. **Close small gaps** (:func:`close_gaps`). A morphological closing of the occupied voxels
   (``gap_voxels`` dilations, then as many erosions) shuts holes up to ``2 * gap_voxels`` voxels
   wide without moving the walls, so narrow drifts stay open.
2. **A rule for the space the fill may enter**:

   - ``closed`` (:func:`closed_space`): the voxel sees rock along all six axis directions
     (+x, -x, +y, -y, +z, -z). Open air outside the mine, or beyond an entrance, fails, so an
     open entrance ends the fill. A scan without a roof fails everywhere.
   - ``open-top`` (:func:`open_top_space`): the voxel has rock below it within a height limit
     (the floor), and rock on both sides along one of the four horizontal lines through it
     (x, y, and the two diagonals: the walls). Air above the walls or outside them has no floor
     within the limit or no walls on both sides; a drift open at its ends keeps its walls on
     both sides, so its free space runs to the end of its floor, and the middle of a crossing
     of two drifts sees wall corners along a diagonal.
3. **Grow from seeds** (:mod:`missionctl.maps.labelling`): only the connected regions of that
   space that hold a seed (or the largest one) become free.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["close_gaps", "closed_space", "enclosed", "floor_within", "open_top_space"]

BoolGrid = npt.NDArray[np.bool_]


def close_gaps(occupied: BoolGrid, gap_voxels: int) -> BoolGrid:
    """The occupied voxels after a closing that shuts holes up to ``2 * gap_voxels`` wide.

    A closing (dilate, then erode) fills holes but, unlike a plain dilation, leaves the walls
    where they are, so narrow drifts stay open. The full 3x3x3 cube, not the 6-neighbour cross:
    a cross-shaped closing cannot shut even a one-voxel hole in a one-voxel-thin surface.
    """
    if gap_voxels <= 0:
        return occupied
    from scipy import ndimage

    structure = np.ones((3, 3, 3), dtype=bool)
    pad = gap_voxels + 1
    shut = ndimage.binary_closing(np.pad(occupied, pad), structure, iterations=gap_voxels)
    inner = tuple(slice(pad, -pad) for _ in range(3))
    return occupied | shut[inner]


def _seen(occupied: BoolGrid, axis: int) -> tuple[BoolGrid, BoolGrid]:
    """Whether rock lies somewhere along the +axis and along the -axis ray of every voxel."""
    plus = np.flip(np.logical_or.accumulate(np.flip(occupied, axis=axis), axis=axis), axis=axis)
    minus = np.logical_or.accumulate(occupied, axis=axis)
    return plus, minus


def _seen_diagonal(occupied: BoolGrid, dy: int) -> tuple[BoolGrid, BoolGrid]:
    """:func:`_seen` along the horizontal diagonal (1, dy, 0), dy = +1 or -1.

    numpy has no accumulate along a diagonal, so it runs one x-slice at a time (a loop over
    the grid's x extent, each step vectorized over a whole y-z slice).
    """
    nx = occupied.shape[0]
    plus = occupied.copy()
    minus = occupied.copy()
    src, dst = (slice(1, None), slice(None, -1)) if dy > 0 else (slice(None, -1), slice(1, None))
    # minus: rock seen towards (-1, -dy); plus: towards (+1, +dy).
    for i in range(1, nx):
        minus[i, src] |= minus[i - 1, dst]
    for i in range(nx - 2, -1, -1):
        plus[i, dst] |= plus[i + 1, src]
    return plus, minus


def enclosed(occupied: BoolGrid, min_directions: int = 6) -> BoolGrid:
    """Voxels that see an occupied voxel along at least ``min_directions`` of the six axis rays.

    Five of six lets a straight drift with an open portal count as enclosed (it sees out of one
    end), but air next to a mesh's outer surface can pass that test too, and leak.
    """
    seen = np.zeros(occupied.shape, dtype=np.uint8)
    for axis in range(3):
        for ray in _seen(occupied, axis):
            seen += ray
    return seen >= min_directions


def closed_space(closed: BoolGrid, min_directions: int = 6) -> BoolGrid:
    """Open voxels the closed rule lets the fill enter (see the module docstring)."""
    return ~closed & enclosed(closed, min_directions)


def floor_within(occupied: BoolGrid, height_voxels: int) -> BoolGrid:
    """Voxels with an occupied voxel at most ``height_voxels`` below them in their column.

    One shifted OR per voxel of height, on booleans: no per-column search, and no grid of
    integers as large as the map.
    """
    out = np.zeros(occupied.shape, dtype=bool)
    nz = occupied.shape[2]
    for drop in range(1, min(height_voxels, nz - 1) + 1):
        out[:, :, drop:] |= occupied[:, :, :-drop]
    return out


def open_top_space(closed: BoolGrid, height_voxels: int) -> BoolGrid:
    """Open voxels the open-top rule lets the fill enter (see the module docstring).

    ``height_voxels``: how many voxels above the floor voxel the free space may reach.
    """
    space = ~closed & floor_within(closed, height_voxels)
    walls = np.zeros(closed.shape, dtype=bool)
    for plus, minus in (_seen(closed, 0), _seen(closed, 1)):
        walls |= plus & minus
    for dy in (1, -1):
        plus, minus = _seen_diagonal(closed, dy)
        walls |= plus & minus
    return space & walls
