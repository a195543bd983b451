"""Small maps for planner tests."""

from __future__ import annotations

import numpy as np

from missionctl.maps import OCCUPIED, UNKNOWN, VoxelMap


def random_map(
    seed: int,
    shape: tuple[int, int, int] = (7, 6, 4),
    *,
    p_rock: float = 0.25,
    p_unknown: float = 0.15,
    resolution_m: float = 0.5,
) -> VoxelMap:
    """A small map of random rock and unknown voxels (seeded)."""
    rng = np.random.default_rng(seed)
    u = rng.random(shape)
    state = np.zeros(shape, np.uint8)
    state[u < p_rock] = OCCUPIED
    state[(u >= p_rock) & (u < p_rock + p_unknown)] = UNKNOWN
    return VoxelMap(state, origin_m=(1.0, -2.0, 0.5), resolution_m=resolution_m)
