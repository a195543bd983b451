"""The risk field of the reference system (docs/planning.md, "Risk field"): the per-voxel cost
rate ``k``.

For a voxel at distance ``d`` [m] from the nearest occupied voxel (centre to centre, from
:func:`scipy.ndimage.distance_transform_edt` with ``sampling=resolution_m``):

- ``c_r = c_u / (d + 1)`` if ``d < r``, else 0;
- ``k = c_r`` for a free voxel and ``k = c_r + c_u`` for an unknown voxel;
- occupied voxels cannot be traversed: ``k = inf``.

The planner's edge cost adds the distance cost ``c_d`` (see :mod:`missionctl.planning`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from missionctl.maps.voxelmap import OCCUPIED, UNKNOWN, VoxelMap
from missionctl.spec.model import RiskParams

__all__ = ["clearance_m", "open_box", "risk_field"]


def open_box(voxel_map: VoxelMap, pad: int = 1) -> tuple[slice, slice, slice]:
    """The index box around every non-occupied voxel, grown by ``pad`` voxels (clipped)."""
    open_space = voxel_map.state != OCCUPIED
    if not open_space.any():
        return (slice(0, 0), slice(0, 0), slice(0, 0))
    box = []
    for axis in range(3):
        others = tuple(a for a in range(3) if a != axis)
        hit = np.flatnonzero(open_space.any(axis=others))
        box.append(
            slice(max(int(hit[0]) - pad, 0), min(int(hit[-1]) + 1 + pad, voxel_map.shape[axis]))
        )
    return (box[0], box[1], box[2])


def clearance_m(voxel_map: VoxelMap) -> npt.NDArray[np.float32]:
    """Distance [m] from every voxel centre to the nearest occupied voxel centre (0 in rock).

    A map without any occupied voxel has infinite clearance everywhere.
    """
    return _clearance_in(voxel_map, open_box(voxel_map))


def _clearance_in(voxel_map: VoxelMap, box: tuple[slice, slice, slice]) -> npt.NDArray[np.float32]:
    """:func:`clearance_m`, given the map's :func:`open_box` (so a caller computes it once)."""
    from scipy.ndimage import distance_transform_edt

    state = voxel_map.state
    out = np.zeros(voxel_map.shape, dtype=np.float32)
    open_space = state[box] != OCCUPIED
    if open_space.all() and not (state == OCCUPIED).any():
        out[:] = np.inf
        return out
    # Only the box around open space matters: outside it everything is rock, and the box's
    # one-voxel rim of rock is at least as near to any voxel inside as rock farther out.
    out[box] = distance_transform_edt(open_space, sampling=voxel_map.resolution_m)
    return out


def risk_field(voxel_map: VoxelMap, risk: RiskParams) -> npt.NDArray[np.float32]:
    """The cost rate ``k = c_r + c_u * [unknown]`` of every voxel; ``inf`` for occupied voxels."""
    box = open_box(voxel_map)
    d = _clearance_in(voxel_map, box)
    c_u = np.float32(risk.unknown_cost)
    state = voxel_map.state
    k = np.full(voxel_map.shape, np.inf, dtype=np.float32)
    # c_u / (d + 1) only where d < r, computed on the open box to keep a 1 M-voxel field cheap.
    db = d[box]
    kb = db + np.float32(1.0)
    np.divide(c_u, kb, out=kb)
    kb[db >= np.float32(risk.radius_m)] = 0.0
    sb = state[box]
    kb[sb == UNKNOWN] += c_u
    kb[sb == OCCUPIED] = np.inf
    k[box] = kb
    return k
