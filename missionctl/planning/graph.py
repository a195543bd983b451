"""The 26-neighbour voxel graph the planner searches, built once per map with numpy.

Nodes are the traversable voxels: every FREE voxel, and every UNKNOWN voxel within
``unknown_reach_m`` of a free voxel (see docs/planning.md for why the reach is bounded). The edge
between 26-neighbours ``a`` and ``b`` costs ``|a - b| * (c_d + (k(a) + k(b)) / 2)``, with
``|a - b|`` in metres and ``k`` the risk field of :func:`missionctl.maps.risk.risk_field`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from missionctl.maps.risk import risk_field
from missionctl.maps.voxelmap import FREE, UNKNOWN, VoxelMap
from missionctl.spec.model import RiskParams

__all__ = ["NEIGHBOUR_OFFSETS", "VoxelGraph", "build_graph", "traversable_mask"]

#: The 13 offsets that, with their negatives, make the 26-neighbourhood.
NEIGHBOUR_OFFSETS: tuple[tuple[int, int, int], ...] = tuple(
    (a, b, c) for a, b, c in itertools.product((-1, 0, 1), repeat=3) if (a, b, c) > (0, 0, 0)
)


@dataclass(frozen=True, eq=False)
class VoxelGraph:
    """The traversable voxels as graph nodes and their symmetric edge costs.

    Attributes
    ----------
    voxels : ndarray of int64, shape (n,)
        Flat (C-order) index of each node's voxel, sorted ascending.
    coords : ndarray of int32, shape (n, 3)
        Voxel index (i, j, k) of each node.
    rate : ndarray of float32, shape (n,)
        The risk field ``k`` at each node.
    matrix : scipy.sparse.csr_matrix, shape (n, n)
        Edge costs, both directions stored (so searches run as directed, without a transpose).
    """

    shape: tuple[int, int, int]
    resolution_m: float
    voxels: npt.NDArray[np.int64]
    coords: npt.NDArray[np.int32]
    rate: npt.NDArray[np.float32]
    matrix: object

    @property
    def n_nodes(self) -> int:
        return len(self.voxels)

    def node_of_index(self, index: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """Node of each voxel index (N, 3); -1 where the voxel is outside or not traversable."""
        ijk = np.atleast_2d(np.asarray(index, dtype=np.int64))
        shape = np.array(self.shape)
        inside = np.all((ijk >= 0) & (ijk < shape), axis=1)
        flat = np.ravel_multi_index(tuple(np.clip(ijk, 0, shape - 1).T), self.shape)
        pos = np.searchsorted(self.voxels, flat)
        pos = np.minimum(pos, max(len(self.voxels) - 1, 0))
        hit = inside & (len(self.voxels) > 0)
        if len(self.voxels):
            hit &= self.voxels[pos] == flat
        return np.where(hit, pos, -1).astype(np.int64)

    @property
    def nbytes(self) -> int:
        m = self.matrix
        sparse = sum(getattr(m, a).nbytes for a in ("data", "indices", "indptr"))
        return int(self.voxels.nbytes + self.coords.nbytes + self.rate.nbytes + sparse)


def traversable_mask(voxel_map: VoxelMap, unknown_reach_m: float) -> npt.NDArray[np.bool_]:
    """FREE voxels, plus UNKNOWN voxels within ``unknown_reach_m`` [m] of a free voxel."""
    state = voxel_map.state
    mask = state == FREE
    unknown = state == UNKNOWN
    if unknown_reach_m <= 0 or not unknown.any():
        return mask
    if math.isinf(unknown_reach_m):
        return mask | unknown
    if not mask.any():
        return mask
    from scipy.ndimage import distance_transform_edt

    to_free = distance_transform_edt(~mask, sampling=voxel_map.resolution_m)
    return mask | (unknown & (to_free <= unknown_reach_m))


def build_graph(voxel_map: VoxelMap, risk: RiskParams, *, unknown_reach_m: float) -> VoxelGraph:
    """The planner's graph over a map, vectorized over the 13 neighbour offsets."""
    from scipy.sparse import csr_matrix

    shape = voxel_map.shape
    res = voxel_map.resolution_m
    trav = traversable_mask(voxel_map, unknown_reach_m)
    voxels = np.flatnonzero(trav).astype(np.int64)
    n = len(voxels)
    rate_grid = risk_field(voxel_map, risk)
    rate = rate_grid.reshape(-1)[voxels]
    del rate_grid
    node_id = np.full(shape, -1, dtype=np.int32)
    node_id.reshape(-1)[voxels] = np.arange(n, dtype=np.int32)
    c_d = float(risk.distance_cost)
    rows: list[npt.NDArray[np.int32]] = []
    cols: list[npt.NDArray[np.int32]] = []
    costs: list[npt.NDArray[np.float64]] = []
    for d in NEIGHBOUR_OFFSETS:
        src = tuple(slice(max(0, -o), s - max(0, o)) for o, s in zip(d, shape, strict=True))
        dst = tuple(slice(max(0, o), s - max(0, -o)) for o, s in zip(d, shape, strict=True))
        a = node_id[src]
        b = node_id[dst]
        both = (a >= 0) & (b >= 0)
        a = a[both]
        b = b[both]
        step_m = res * math.sqrt(sum(abs(o) for o in d))
        w = step_m * (c_d + 0.5 * (rate[a].astype(np.float64) + rate[b]))
        rows += [a, b]
        cols += [b, a]
        costs += [w, w]
    del node_id
    row = np.concatenate(rows) if rows else np.zeros(0, np.int32)
    col = np.concatenate(cols) if cols else np.zeros(0, np.int32)
    data = np.concatenate(costs) if costs else np.zeros(0)
    # Zero-cost edges (c_d = 0 far from walls) would vanish from a sparse matrix; keep them as a
    # tiny positive cost so the graph's connectivity is the map's.
    np.maximum(data, 1e-12, out=data)
    matrix = csr_matrix((data, (row, col)), shape=(n, n))
    coords = np.stack(np.unravel_index(voxels, shape), axis=1).astype(np.int32)
    return VoxelGraph(
        shape=shape, resolution_m=res, voxels=voxels, coords=coords, rate=rate, matrix=matrix
    )
