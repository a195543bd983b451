"""The 26-neighbour voxel graph the planner searches, built once per map with numpy.

Nodes are the traversable voxels: every FREE voxel, and every UNKNOWN voxel within
``unknown_reach_m`` of a free voxel (see docs/planning.md for why the reach is bounded), that
lie under the flight ceiling (:mod:`missionctl.maps.ceiling`) when there is one. The edge
between 26-neighbours ``a`` and ``b`` costs ``|a - b| * (c_d + (k(a) + k(b)) / 2)``, with
``|a - b|`` in metres and ``k`` the risk field of :func:`missionctl.maps.risk.risk_field`.
A diagonal edge exists only if every voxel of the box it spans is traversable (no corner
cutting), so a path never touches rock, not even along a voxel edge.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from missionctl.maps.ceiling import under_ceiling
from missionctl.maps.progress import Report, noop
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
    _dense: dict[str, tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]] = field(
        default_factory=dict, repr=False
    )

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

    def rate_grid(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.int64]]:
        """``k`` on a dense box around the nodes (``inf`` off the nodes), and the box's corner.

        The box reaches one voxel past the outermost nodes. Built on first use (paths need it:
        a line-of-sight test is then one gather, not a search per voxel) and kept; 4 bytes per
        voxel of the box.
        """
        cached = self._dense.get("rate")
        if cached is None:
            lo = (
                self.coords.min(axis=0).astype(np.int64) - 1
                if self.n_nodes
                else np.zeros(3, np.int64)
            )
            hi = self.coords.max(axis=0).astype(np.int64) + 2 if self.n_nodes else lo
            grid = np.full(tuple(int(v) for v in hi - lo), np.inf, dtype=np.float32)
            c = self.coords - lo
            grid[c[:, 0], c[:, 1], c[:, 2]] = self.rate
            cached = (grid, lo)
            self._dense["rate"] = cached
        return cached

    @property
    def nbytes(self) -> int:
        m = self.matrix
        sparse = sum(getattr(m, a).nbytes for a in ("data", "indices", "indptr"))
        return int(self.voxels.nbytes + self.coords.nbytes + self.rate.nbytes + sparse)


def traversable_mask(
    voxel_map: VoxelMap, unknown_reach_m: float, ceiling_m: float | None = None
) -> npt.NDArray[np.bool_]:
    """FREE voxels, plus UNKNOWN voxels within ``unknown_reach_m`` [m] of a free voxel, under
    the flight ceiling ``ceiling_m`` [m above the floor] if one is given."""
    mask = _reachable(voxel_map, unknown_reach_m)
    if ceiling_m is not None:
        mask &= under_ceiling(voxel_map, ceiling_m)
    return mask


def _reachable(voxel_map: VoxelMap, unknown_reach_m: float) -> npt.NDArray[np.bool_]:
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


def build_graph(
    voxel_map: VoxelMap,
    risk: RiskParams,
    *,
    unknown_reach_m: float,
    ceiling_m: float | None = None,
    report: Report | None = None,
) -> VoxelGraph:
    """The planner's graph over a map, vectorized over the 26 neighbour offsets.

    The CSR matrix is assembled directly from an (n, 26) neighbour table, row by row, so no
    sort of the edge list is needed.
    """
    from scipy.sparse import csr_matrix

    shape = voxel_map.shape
    res = voxel_map.resolution_m
    note = report or noop
    stage = "building the planner's graph"
    note(stage, 0.0)
    trav = traversable_mask(voxel_map, unknown_reach_m, ceiling_m)
    voxels = np.flatnonzero(trav).astype(np.int64)
    n = len(voxels)
    coords = np.stack(np.unravel_index(voxels, shape), axis=1).astype(np.int32)
    note(stage, 0.2)
    rate = risk_field(voxel_map, risk).reshape(-1)[voxels]
    note(stage, 0.5)
    # Node ids on the box around the nodes, padded by one voxel of "no node" so that every
    # neighbour lookup stays in bounds. C order inside the box is the order of the sorted flat
    # indices, so node ids follow it.
    lo = coords.min(axis=0) if n else np.zeros(3, dtype=np.int32)
    hi = coords.max(axis=0) + 1 if n else np.zeros(3, dtype=np.int32)
    box = tuple(slice(int(a), int(b)) for a, b in zip(lo, hi, strict=True))
    node_id = np.full(tuple(int(b - a) + 2 for a, b in zip(lo, hi, strict=True)), -1, np.int32)
    node_id[1:-1, 1:-1, 1:-1][trav[box]] = np.arange(n, dtype=np.int32)
    del trav
    strides = np.array([node_id.shape[1] * node_id.shape[2], node_id.shape[2], 1], np.int64)
    here = (coords - lo + 1).astype(np.int64) @ strides
    flat_ids = node_id.reshape(-1)
    offsets = [d for d in itertools.product((-1, 0, 1), repeat=3) if d != (0, 0, 0)]
    neighbours = np.empty((n, len(offsets)), dtype=np.int32)
    for col, d in enumerate(offsets):
        neighbours[:, col] = flat_ids[here + int(np.dot(d, strides))]
    del node_id, flat_ids, here
    step_m = res * np.sqrt(np.abs(np.array(offsets)).sum(axis=1))
    exists = neighbours >= 0
    # No corner cutting: a diagonal step is an edge only if every voxel of the box it spans is a
    # node, so a straight move between voxel centres never touches rock, not even an edge of it.
    column = {d: c for c, d in enumerate(offsets)}
    valid = exists.copy()
    for col, d in enumerate(offsets):
        for sub in itertools.product(*[(0, o) if o else (0,) for o in d]):
            if sub != (0, 0, 0) and sub != d:
                valid[:, col] &= exists[:, column[sub]]
    rows, cols = np.nonzero(valid)
    nbr = neighbours[rows, cols]
    rate64 = rate.astype(np.float64)
    data = step_m[cols] * (risk.distance_cost + 0.5 * (rate64[rows] + rate64[nbr]))
    # Zero-cost edges (c_d = 0 far from walls) would vanish from a sparse matrix; keep them as a
    # tiny positive cost so the graph's connectivity is the map's.
    np.maximum(data, 1e-12, out=data)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(valid.sum(axis=1), out=indptr[1:])
    matrix = csr_matrix((data, nbr, indptr), shape=(n, n))
    note(stage, 1.0)
    return VoxelGraph(
        shape=shape, resolution_m=res, voxels=voxels, coords=coords, rate=rate, matrix=matrix
    )
