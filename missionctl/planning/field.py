"""Cost-to-go fields: one Dijkstra from a goal gives cost and length from every voxel to it.

The graph is symmetric, so the cost from the goal to a voxel is the cost from that voxel to the
goal, and the shortest-path tree rooted at the goal gives every voxel's next step towards it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from missionctl.planning.graph import VoxelGraph

__all__ = [
    "NO_STEP",
    "POOL_MIN_FIELDS",
    "CostToGoField",
    "SearchTree",
    "compute_field",
    "compute_fields",
    "field_arrays",
    "field_from",
    "nearest_search",
    "path_length_m",
    "tree_lengths_m",
]


#: The 27 offsets of a step code: ``code = 9 (dx + 1) + 3 (dy + 1) + (dz + 1)``; 13 is no step.
_OFFSETS = np.array(
    [(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)], dtype=np.int64
)
#: The step code of a node with no next step (the goal, and where the goal is unreachable).
NO_STEP = np.uint8(255)


@dataclass(frozen=True, eq=False)
class CostToGoField:
    """Path length from every traversable voxel to one goal voxel, and the way there.

    Arrays are indexed by graph node (see :class:`VoxelGraph`) and stored compactly: the length
    as float32 and the next step towards the goal as one byte (which of the 26 neighbours), 5
    bytes per traversable voxel, so that the fields of 500 tasks on a 100,000-voxel mine fit in
    250 MB. The least cost itself is not kept: :attr:`cost` recomputes it (one Dijkstra), and a
    path's cost is summed along the path (:meth:`path_cost`).

    Attributes
    ----------
    goal_node : int
        The graph node of the goal voxel.
    length_m : ndarray of float32
        Length [m] of the least-cost voxel path to the goal (``inf`` where unreachable).
    step : ndarray of uint8
        The next step on that path, as a neighbour code; :data:`NO_STEP` at the goal and where
        the goal is unreachable.
    graph : VoxelGraph
        The graph the field was computed on (not copied).
    """

    goal_node: int
    length_m: npt.NDArray[np.float32]
    step: npt.NDArray[np.uint8]
    graph: VoxelGraph = field(repr=False)

    @property
    def nbytes(self) -> int:
        return int(self.length_m.nbytes + self.step.nbytes)

    def next_nodes(self, nodes: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """The next node towards the goal of each of ``nodes``; -1 at the goal or unreachable."""
        n = np.asarray(nodes, dtype=np.int64).reshape(-1)
        code = self.step[n]
        moved = code != NO_STEP
        ijk = self.graph.coords[n].astype(np.int64) + _OFFSETS[np.where(moved, code, 13)]
        return np.where(moved, self.graph.node_of_index(ijk), -1)

    @property
    def next_node(self) -> npt.NDArray[np.int64]:
        """The next node of every node (computed: 8 bytes per node while it is held)."""
        return self.next_nodes(np.arange(len(self.step)))

    @property
    def cost(self) -> npt.NDArray[np.float64]:
        """Least cost to the goal from every node (``inf`` where unreachable), recomputed."""
        from scipy.sparse.csgraph import dijkstra

        return np.asarray(dijkstra(self.graph.matrix, directed=True, indices=self.goal_node))

    def node_path(self, node: int) -> npt.NDArray[np.int64]:
        """Nodes from ``node`` to the goal along the least-cost path (``node`` must reach it)."""
        out = [node]
        # One step per voxel of *this path* (hundreds), not per voxel of the map.
        while out[-1] != self.goal_node:
            out.append(int(self.next_nodes([out[-1]])[0]))
        return np.asarray(out, dtype=np.int64)

    def path_cost(self, nodes: npt.NDArray[np.int64]) -> float:
        """The cost of a node path: the sum of its edges' costs."""
        if len(nodes) < 2:
            return 0.0
        m = self.graph.matrix
        return float(np.asarray(m[nodes[:-1], nodes[1:]]).sum())  # type: ignore[index]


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


def _arrays(
    graph: VoxelGraph, goal_node: int
) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    """The length and step arrays of one field (what a worker process sends back)."""
    from scipy.sparse.csgraph import dijkstra

    _, parent = dijkstra(graph.matrix, directed=True, indices=goal_node, return_predecessors=True)
    parent = parent.astype(np.int32)
    length = tree_lengths_m(graph, parent, goal_node)
    moved = parent >= 0
    delta = graph.coords[np.where(moved, parent, 0)].astype(np.int64) - graph.coords
    code = 9 * (delta[:, 0] + 1) + 3 * (delta[:, 1] + 1) + (delta[:, 2] + 1)
    return length.astype(np.float32), np.where(moved, code, NO_STEP).astype(np.uint8)


def compute_field(graph: VoxelGraph, goal_node: int) -> CostToGoField:
    """One Dijkstra (compiled, :func:`scipy.sparse.csgraph.dijkstra`) from the goal node."""
    length, step = _arrays(graph, goal_node)
    return CostToGoField(goal_node=int(goal_node), length_m=length, step=step, graph=graph)


#: Fewer fields than this are computed in this process: a pool's start (workers import numpy
#: and scipy and receive the graph) costs about as much as 30 fields of a 100,000-voxel map.
POOL_MIN_FIELDS = 32

_WORKER_GRAPH: VoxelGraph | None = None


def _worker_init(graph: VoxelGraph) -> None:
    global _WORKER_GRAPH
    _WORKER_GRAPH = graph


def _worker_field(goal_node: int) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8]]:
    assert _WORKER_GRAPH is not None
    return _arrays(_WORKER_GRAPH, goal_node)


def workers_available() -> int:
    """The processors this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def compute_fields(
    graph: VoxelGraph, goal_nodes: Sequence[int], *, workers: int | None = None
) -> list[CostToGoField]:
    """The fields of many goals: in a process pool when there are enough of them.

    Dijkstra holds the interpreter lock, so threads would not help; ``workers`` processes
    (default: the processors available) each compute a share and send back 5 bytes a voxel per
    field. The workers are forked, so they share the graph and never import the caller's main
    script again; forking a process that runs other threads is not safe, so then, as on one
    processor or for fewer than :data:`POOL_MIN_FIELDS` goals, the fields are computed here.
    """
    import threading

    goals = [int(g) for g in goal_nodes]
    n_workers = workers_available() if workers is None else workers
    alone = threading.active_count() == 1
    if n_workers < 2 or len(goals) < POOL_MIN_FIELDS or not alone or os.name != "posix":
        return [compute_field(graph, g) for g in goals]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(
        max_workers=min(n_workers, len(goals)),
        mp_context=context,
        initializer=_worker_init,
        initargs=(graph,),
    ) as pool:
        chunk = max(1, len(goals) // (4 * n_workers))
        results = list(pool.map(_worker_field, goals, chunksize=chunk))
    return [
        CostToGoField(goal_node=g, length_m=length, step=step, graph=graph)
        for g, (length, step) in zip(goals, results, strict=True)
    ]


def field_arrays(field: CostToGoField) -> dict[str, npt.NDArray[np.generic]]:
    """A field as the arrays of a map-cache entry (kind ``field``)."""
    return {
        "goal_node": np.asarray(field.goal_node, dtype=np.int64),
        "length_m": field.length_m,
        "step": field.step,
    }


def field_from(
    arrays: dict[str, npt.NDArray[np.generic]], graph: VoxelGraph, goal_node: int
) -> CostToGoField | None:
    """The field a cache entry holds, or None if it is not a field of this goal and graph size."""
    n_nodes = graph.n_nodes
    try:
        if int(arrays["goal_node"]) != goal_node:
            return None
        length = np.asarray(arrays["length_m"], dtype=np.float32)
        step = np.asarray(arrays["step"], dtype=np.uint8)
    except (KeyError, ValueError, TypeError):
        return None
    if not length.shape == step.shape == (n_nodes,) or not 0 <= goal_node < n_nodes:
        return None
    if n_nodes and not np.all((step < 27) | (step == NO_STEP)):
        return None  # a step that is no neighbour would walk a path off the graph
    return CostToGoField(goal_node=goal_node, length_m=length, step=step, graph=graph)


@dataclass(frozen=True, eq=False)
class SearchTree:
    """A least-cost search from one start node, settled up to ``limit`` of cost.

    Every node with ``cost <= limit`` has its least cost and its way back to the root
    (``parent``); the others are ``inf`` and -1. The graph is symmetric, so the reversed way back
    is a least-cost path from the root out to the node, as a goal's field would give it.
    """

    root: int
    cost: npt.NDArray[np.float64]
    parent: npt.NDArray[np.int32]
    limit: float
    graph: VoxelGraph = field(repr=False)

    def node_path(self, node: int) -> npt.NDArray[np.int64]:
        """Nodes from the root to ``node`` (which must be settled)."""
        out = [int(node)]
        parent, root = self.parent, self.root
        while out[-1] != root:
            out.append(int(parent[out[-1]]))
        return np.asarray(out[::-1], dtype=np.int64)

    def lengths_m(self, nodes: npt.NDArray[np.int64]) -> npt.NDArray[np.float64]:
        """Length [m] of the way from the root to each of ``nodes`` (settled)."""
        return np.array([path_length_m(self.graph, self.node_path(n)) for n in nodes.tolist()])


def path_length_m(graph: VoxelGraph, nodes: npt.NDArray[np.int64]) -> float:
    """Length [m] of a path of 26-neighbour steps: each is 1, 2 or 3 axes of one voxel."""
    if len(nodes) < 2:
        return 0.0
    steps = np.count_nonzero(np.diff(graph.coords[nodes], axis=0), axis=1)
    return float(np.sqrt(steps).sum() * graph.resolution_m)


def nearest_search(
    graph: VoxelGraph,
    start: int,
    targets: npt.NDArray[np.bool_],
    k: int,
    *,
    limit: float,
) -> tuple[SearchTree, npt.NDArray[np.int64]]:
    """The ``k`` target nodes cheapest to reach from ``start`` (fewer if fewer can be reached).

    A Dijkstra bounded at ``limit`` of cost (:func:`scipy.sparse.csgraph.dijkstra`), widened
    fourfold until it settles ``k`` targets or the whole region of ``start``: a search settles
    the nearest few hundred voxels, not the map. Returns the search and the targets found,
    cheapest first.
    """
    from scipy.sparse.csgraph import dijkstra

    want = min(int(k), int(np.count_nonzero(targets)))
    limit = max(float(limit), 1e-9)
    reached = -1
    while True:
        cost, parent = dijkstra(
            graph.matrix, directed=True, indices=start, limit=limit, return_predecessors=True
        )
        settled = np.isfinite(cost)
        hit = np.flatnonzero(settled & targets)
        n_settled = int(np.count_nonzero(settled))
        if len(hit) >= want or n_settled == reached or math.isinf(limit):
            break
        reached = n_settled
        limit *= 4.0
    tree = SearchTree(int(start), cost, parent.astype(np.int32), limit, graph)
    order = np.argsort(cost[hit], kind="stable")[:want]
    return tree, hit[order].astype(np.int64)
