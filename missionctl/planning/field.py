"""Cost-to-go fields: one Dijkstra from a goal gives cost and length from every voxel to it.

The graph is symmetric, so the cost from the goal to a voxel is the cost from that voxel to the
goal, and the shortest-path tree rooted at the goal gives every voxel's next step towards it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from missionctl.planning.graph import VoxelGraph

__all__ = ["CostToGoField", "compute_field", "field_arrays", "field_from", "tree_lengths_m"]


@dataclass(frozen=True, eq=False)
class CostToGoField:
    """Least cost and path length from every traversable voxel to one goal voxel.

    Arrays are indexed by graph node (see :class:`VoxelGraph`) and stored compactly (float32,
    int32): about 12 bytes per traversable voxel.

    Attributes
    ----------
    goal_node : int
        The graph node of the goal voxel.
    cost : ndarray of float32
        Least cost to the goal (``inf`` where unreachable).
    length_m : ndarray of float32
        Length [m] of that least-cost voxel path (``inf`` where unreachable).
    next_node : ndarray of int32
        Next node on the least-cost path towards the goal; -1 at the goal and where unreachable.
    """

    goal_node: int
    cost: npt.NDArray[np.float32]
    length_m: npt.NDArray[np.float32]
    next_node: npt.NDArray[np.int32]

    @property
    def nbytes(self) -> int:
        return int(self.cost.nbytes + self.length_m.nbytes + self.next_node.nbytes)

    def node_path(self, node: int) -> npt.NDArray[np.int64]:
        """Nodes from ``node`` to the goal along the least-cost path (``node`` must reach it)."""
        out = [node]
        nxt = self.next_node
        # One step per voxel of *this path* (hundreds), not per voxel of the map.
        while out[-1] != self.goal_node:
            out.append(int(nxt[out[-1]]))
        return np.asarray(out, dtype=np.int64)


def tree_lengths_m(
    graph: VoxelGraph, parent: npt.NDArray[np.int32], root: int
) -> npt.NDArray[np.float64]:
    """Length [m] from every node to the root along a shortest-path tree, by pointer jumping.

    Each round doubles the stretch every node has summed, so ``log2(depth)`` vectorized rounds
    replace a walk per node. Nodes not in the tree get ``inf``.
    """
    n = len(parent)
    own = np.arange(n, dtype=np.int64)
    up = np.where(parent >= 0, parent, own).astype(np.int64)
    steps = graph.coords[up] - graph.coords
    # A 26-neighbour step has 1, 2 or 3 non-zero axes: its length is sqrt(that) voxels.
    acc = np.sqrt(np.count_nonzero(steps, axis=1).astype(np.float64)) * graph.resolution_m
    while True:
        up_up = up[up]
        if np.array_equal(up_up, up):
            break
        acc += acc[up]
        up = up_up
    acc[up != root] = np.inf
    return acc


def compute_field(graph: VoxelGraph, goal_node: int) -> CostToGoField:
    """One Dijkstra (compiled, :func:`scipy.sparse.csgraph.dijkstra`) from the goal node."""
    from scipy.sparse.csgraph import dijkstra

    cost, parent = dijkstra(
        graph.matrix, directed=True, indices=goal_node, return_predecessors=True
    )
    parent = parent.astype(np.int32)
    length = tree_lengths_m(graph, parent, goal_node)
    return CostToGoField(
        goal_node=int(goal_node),
        cost=cost.astype(np.float32),
        length_m=length.astype(np.float32),
        next_node=np.where(parent < 0, -1, parent).astype(np.int32),
    )


def field_arrays(field: CostToGoField) -> dict[str, npt.NDArray[np.generic]]:
    """A field as the arrays of a map-cache entry (kind ``field``)."""
    return {
        "goal_node": np.asarray(field.goal_node, dtype=np.int64),
        "cost": field.cost,
        "length_m": field.length_m,
        "next_node": field.next_node,
    }


def field_from(
    arrays: dict[str, npt.NDArray[np.generic]], goal_node: int, n_nodes: int
) -> CostToGoField | None:
    """The field a cache entry holds, or None if it is not a field of this goal and graph size."""
    try:
        if int(arrays["goal_node"]) != goal_node:
            return None
        cost = np.asarray(arrays["cost"], dtype=np.float32)
        length = np.asarray(arrays["length_m"], dtype=np.float32)
        nxt = np.asarray(arrays["next_node"], dtype=np.int32)
    except (KeyError, ValueError, TypeError):
        return None
    if not cost.shape == length.shape == nxt.shape == (n_nodes,):
        return None
    if n_nodes and (nxt.min() < -1 or nxt.max() >= n_nodes or not 0 <= goal_node < n_nodes):
        return None  # a next step off the graph would walk a path out of bounds
    return CostToGoField(goal_node=goal_node, cost=cost, length_m=length, next_node=nxt)
