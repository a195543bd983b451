"""The risk field of DESIGN.md, equations (3) and (4): the per-voxel cost rate ``k``.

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

__all__ = ["clearance_m", "risk_field"]


def clearance_m(voxel_map: VoxelMap) -> npt.NDArray[np.float32]:
    """Distance [m] from every voxel centre to the nearest occupied voxel centre (0 in rock).

    A map without any occupied voxel has infinite clearance everywhere.
    """
    from scipy.ndimage import distance_transform_edt

    open_space = voxel_map.state != OCCUPIED
    if open_space.all():
        return np.full(voxel_map.shape, np.inf, dtype=np.float32)
    d = distance_transform_edt(open_space, sampling=voxel_map.resolution_m)
    return np.asarray(d, dtype=np.float32)


def risk_field(voxel_map: VoxelMap, risk: RiskParams) -> npt.NDArray[np.float32]:
    """The cost rate ``k = c_r + c_u * [unknown]`` of every voxel; ``inf`` for occupied voxels."""
    d = clearance_m(voxel_map)
    c_u = np.float32(risk.unknown_cost)
    # c_u / (d + 1) only where d < r; computed in place to keep a 1 M-voxel field cheap.
    k = d + np.float32(1.0)
    np.divide(c_u, k, out=k)
    k[d >= np.float32(risk.radius_m)] = 0.0
    state = voxel_map.state
    k[state == UNKNOWN] += c_u
    k[state == OCCUPIED] = np.inf
    return k
