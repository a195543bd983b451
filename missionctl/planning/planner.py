"""The risk-aware planner: cost-to-go fields cached per goal voxel, bids and paths read off them."""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import numpy.typing as npt

from missionctl.errors import NoPath
from missionctl.maps.cache import MapCache, cache_key
from missionctl.maps.diagnosis import diagnose
from missionctl.maps.voxelmap import VoxelMap, format_point
from missionctl.planning.field import (
    CostToGoField,
    SearchTree,
    compute_field,
    compute_fields,
    field_arrays,
    field_from,
    nearest_search,
    path_length_m,
)
from missionctl.planning.graph import VoxelGraph, build_graph
from missionctl.planning.path import PlannedPath, polyline_length_m, simplify
from missionctl.spec.model import RiskParams, Vec3

__all__ = ["DEFAULT_UNKNOWN_REACH_M", "KEPT_SEARCHES", "Planner"]

#: How far [m] into unknown space, from the nearest free voxel, the planner may go by default.
DEFAULT_UNKNOWN_REACH_M = 1.0
#: How many bounded searches (:meth:`Planner.nearest`) a planner keeps, by start voxel: an agent
#: bids from where it hovers and flies from there next, and agents share their planner.
KEPT_SEARCHES = 16


class Planner:
    """Risk-aware least-cost paths over a :class:`VoxelMap` (see docs/planning.md).

    Parameters
    ----------
    voxel_map : VoxelMap
        The map; it is not copied and must not change.
    risk : RiskParams
        Risk radius ``r`` [m], unknown cost ``c_u`` and distance cost ``c_d``.
    unknown_reach_m : float
        Unknown voxels within this distance [m] of a free voxel are traversable (at the extra
        cost ``c_u``); ``math.inf`` makes every unknown voxel traversable, 0 none.
    max_cached_fields : int, optional
        Keep at most this many cost-to-go fields (least recently used are dropped); unbounded
        by default. A field takes about 12 bytes per traversable voxel.
    ceiling_m : float, optional
        Flight ceiling [m above the floor] (:mod:`missionctl.maps.ceiling`): no path, bid or
        shortcut goes above it. None: no ceiling.
    graph : VoxelGraph, optional
        The graph, already built for exactly these map, risk, reach and ceiling (a cached one,
        see :mod:`missionctl.planning.cache`); built here by default.
    cache : MapCache, optional
        With ``graph_key`` (the graph's content address): cost-to-go fields are also kept in
        this map cache, as entries of kind ``field``, and found there again by the next run.
    graph_key : str, optional
        The content address of ``graph`` (:func:`missionctl.planning.cache.graph_key`).

    Examples
    --------
    >>> from missionctl.maps import generate_tunnels
    >>> planner = Planner(generate_tunnels(seed=7), RiskParams())
    >>> round(planner.length_m((4.0, 30.0, 1.0), (30.0, 30.0, 2.0)), 1) >= 26.0
    True
    """

    def __init__(
        self,
        voxel_map: VoxelMap,
        risk: RiskParams | None = None,
        *,
        unknown_reach_m: float = DEFAULT_UNKNOWN_REACH_M,
        max_cached_fields: int | None = None,
        ceiling_m: float | None = None,
        graph: VoxelGraph | None = None,
        cache: MapCache | None = None,
        graph_key: str | None = None,
    ) -> None:
        self.voxel_map = voxel_map
        self.risk = risk if risk is not None else RiskParams()
        self.unknown_reach_m = float(unknown_reach_m)
        self.max_cached_fields = max_cached_fields
        self.ceiling_m = ceiling_m
        self.graph: VoxelGraph = (
            graph
            if graph is not None
            else build_graph(
                voxel_map, self.risk, unknown_reach_m=self.unknown_reach_m, ceiling_m=ceiling_m
            )
        )
        self._fields: OrderedDict[int, CostToGoField] = OrderedDict()
        self._store = cache if graph_key is not None else None
        self._graph_key = graph_key
        self._labels: npt.NDArray[np.int32] | None = None
        self._searches: OrderedDict[int, SearchTree] = OrderedDict()
        self._edge_max = math.nan
        self._reach = 0.0

    # -- points -----------------------------------------------------------------------------
    def nodes_at(self, points_m: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """Graph node of each point of (N, 3); -1 outside the map or off the traversable space."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
        return self.graph.node_of_index(self.voxel_map.world_to_index(pts))

    def nearest_free(self, point_m: npt.ArrayLike) -> tuple[Vec3, float]:
        """The centre of the free voxel nearest to a point, and its distance [m]."""
        centre, dist = self.voxel_map.nearest_free(point_m)
        return (float(centre[0]), float(centre[1]), float(centre[2])), dist

    def node_at(self, point_m: npt.ArrayLike, role: str = "point") -> int:
        """The graph node of a point, or :class:`NoPath` saying why there is none, in the words
        of :mod:`missionctl.maps.diagnosis`.

        ``role`` ("start", "goal", ...) names the point in the message.
        """
        p = np.asarray(point_m, dtype=float).reshape(3)
        node = int(self.nodes_at(p)[0])
        if node >= 0:
            return node
        problem = diagnose(self.voxel_map, p, ceiling_m=self.ceiling_m)
        if problem is None:  # pragma: no cover - every free voxel under the ceiling is a node
            raise NoPath(f"{role} {format_point(p)} is not traversable")
        raise NoPath(f"{role} {problem}")

    # -- fields -----------------------------------------------------------------------------
    def field(self, goal_m: npt.ArrayLike) -> CostToGoField:
        """The cost-to-go field of the goal's voxel (computed once, then cached).

        Raises
        ------
        NoPath
            If the goal is outside the map or not traversable.
        """
        return self._field_of(self.node_at(goal_m, "goal"))

    def fields(self, goals_m: npt.ArrayLike) -> list[CostToGoField | None]:
        """The cost-to-go field of each goal (M, 3), None for a goal the planner refuses.

        The missing ones are computed together, in a process pool when there are many
        (:func:`~missionctl.planning.field.compute_fields`): a round that announces 500 new
        tasks gets their fields at once.
        """
        pts = np.asarray(goals_m, dtype=float).reshape(-1, 3)
        nodes = self.nodes_at(pts)
        missing = list(dict.fromkeys(int(n) for n in nodes if n >= 0 and n not in self._fields))
        computed = []
        for n in missing:
            stored = self._stored_field(n)
            if stored is None:
                computed.append(n)
            else:
                self._keep(stored)
        for f in compute_fields(self.graph, computed):
            self._save(f)
            self._keep(f)
        return [None if n < 0 else self._field_of(int(n)) for n in nodes]

    def _keep(self, field: CostToGoField) -> None:
        """Hold a field in memory (least recently used dropped past ``max_cached_fields``)."""
        self._fields[field.goal_node] = field
        if self.max_cached_fields is not None:
            while len(self._fields) > max(1, self.max_cached_fields):
                self._fields.popitem(last=False)

    def _save(self, field: CostToGoField) -> None:
        """Keep a newly computed field in the map cache too, when the planner has one."""
        if self._store is not None:
            self._store.store("field", self._field_key(field.goal_node), field_arrays(field))

    def _field_of(self, goal_node: int) -> CostToGoField:
        cached = self._fields.get(goal_node)
        if cached is not None:
            self._fields.move_to_end(goal_node)
            return cached
        field = self._stored_field(goal_node)
        if field is None:
            field = compute_field(self.graph, goal_node)
            self._save(field)
        self._keep(field)
        return field

    def _field_key(self, goal_node: int) -> str:
        return cache_key("field", self._graph_key, int(goal_node))

    def _stored_field(self, goal_node: int) -> CostToGoField | None:
        if self._store is None:
            return None
        arrays = self._store.load("field", self._field_key(goal_node))
        return None if arrays is None else field_from(arrays, self.graph, goal_node)

    def components(self) -> npt.NDArray[np.int32]:
        """The connected region of every node (one label per region, computed once).

        The graph is symmetric, so a start reaches a goal exactly when both lie in one region:
        one labelling answers every reachability question without a cost-to-go field.
        """
        if self._labels is None:
            from scipy.sparse.csgraph import connected_components

            _, labels = connected_components(self.graph.matrix, directed=False)
            self._labels = labels.astype(np.int32)
        return self._labels

    def reachable(self, starts_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether each start (N, 3) can reach the goal: both traversable, in one region."""
        starts = self.nodes_at(starts_m)
        goal = int(self.nodes_at(goal_m)[0])
        if goal < 0:
            return np.zeros(len(starts), dtype=bool)
        labels = self.components()
        return (starts >= 0) & (labels[np.maximum(starts, 0)] == labels[goal])

    def nearest(
        self, start_m: npt.ArrayLike, targets: npt.NDArray[np.bool_], k: int
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        """The ``k`` nodes of ``targets`` (a mask over the graph's nodes) that the start reaches
        at least cost, cheapest first, and their path lengths [m]; fewer if fewer are reachable.

        One Dijkstra bounded to the nearest of them (:func:`~.field.nearest_search`) instead of
        a cost-to-go field per target: a pool of 10,000 tasks has no room for their fields. The
        search is kept, and :meth:`path` from the same start voxel to a node it settled is read
        off it.
        """
        start = int(self.nodes_at(start_m)[0])
        if start < 0 or k < 1:
            return np.zeros(0, np.int64), np.zeros(0)
        if math.isnan(self._edge_max):
            data = np.asarray(getattr(self.graph.matrix, "data", np.zeros(1)))
            self._edge_max = float(data.max()) if data.size else 1.0
        tree = self._searches.get(start)
        if tree is not None:
            self._searches.move_to_end(start)
            hit = np.flatnonzero(np.isfinite(tree.cost) & targets)
            if len(hit) >= k or math.isinf(tree.limit):
                hit = hit[np.argsort(tree.cost[hit], kind="stable")[:k]]
                return hit.astype(np.int64), tree.lengths_m(hit)
        # The last search's reach is the best guess for this one (the agent moved on by a task,
        # the pool by one less): a search costs little more than the voxels it settles.
        tree, hit = nearest_search(
            self.graph, start, targets, k, limit=max(2.0 * self._edge_max, 1.5 * self._reach)
        )
        if len(hit):
            self._reach = float(tree.cost[hit[-1]])
        self._searches[start] = tree
        while len(self._searches) > KEPT_SEARCHES:
            self._searches.popitem(last=False)
        return hit, tree.lengths_m(hit)

    def _search_from(self, start_node: int, goal_node: int) -> SearchTree | None:
        tree = self._searches.get(start_node) if start_node >= 0 and goal_node >= 0 else None
        if tree is None or not math.isfinite(float(tree.cost[goal_node])):
            return None
        return tree

    @property
    def cached_fields(self) -> int:
        return len(self._fields)

    def clear_cache(self) -> None:
        """Forget every cached cost-to-go field and kept search."""
        self._fields.clear()
        self.clear_searches()

    def clear_searches(self) -> None:
        """Forget the kept searches (a new mission on this planner: its paths must not depend
        on where an earlier one bid from)."""
        self._searches.clear()
        self._reach = 0.0

    # -- lengths and costs ------------------------------------------------------------------
    def lengths_m(self, starts_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Least-cost path length [m] from each start (N, 3) to the goal; ``inf`` if unreachable.

        A start outside the map or in rock also gives ``inf``. A bad goal raises NoPath.
        """
        field = self.field(goal_m)
        return self._lookup(field.length_m, self.nodes_at(starts_m))

    def costs(self, starts_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Least cost from each start (N, 3) to the goal; ``inf`` if unreachable."""
        field = self.field(goal_m)
        return self._lookup(field.cost.astype(np.float32), self.nodes_at(starts_m))

    def length_matrix_m(
        self, starts_m: npt.ArrayLike, goals_m: npt.ArrayLike
    ) -> npt.NDArray[np.float64]:
        """Path lengths [m] from each start (N, 3) to each goal (M, 3), shape (N, M).

        ``inf`` where a start cannot reach a goal. Every goal must be traversable (else NoPath).
        """
        starts = self.nodes_at(starts_m)
        goals = np.asarray(goals_m, dtype=float).reshape(-1, 3)
        goal_nodes = self.nodes_at(goals)
        out = np.empty((len(starts), len(goals)))
        hit = np.maximum(starts, 0)
        fields = self._fields
        # One vectorized locate for all points, then one dict lookup and gather per goal.
        for j, node in enumerate(goal_nodes.tolist()):
            field = fields.get(node) if node >= 0 else None
            if field is None:
                field = self.field(goals[j])  # computes it, or raises NoPath naming the goal
            out[:, j] = field.length_m[hit]
        out[starts < 0, :] = np.inf
        return out

    @staticmethod
    def _lookup(
        values: npt.NDArray[np.float32], nodes: npt.NDArray[np.int64]
    ) -> npt.NDArray[np.float64]:
        out = values[np.maximum(nodes, 0)].astype(np.float64)
        out[nodes < 0] = np.inf
        return out

    def _pair(self, start_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> tuple[int, CostToGoField]:
        goal_node = self.node_at(goal_m, "goal")
        start_node = self.node_at(start_m, "start")
        field = self._field_of(goal_node)
        if not math.isfinite(float(field.length_m[start_node])):
            raise NoPath(
                f"no path from start {format_point(start_m)} to goal {format_point(goal_m)}: "
                "they lie in separate open regions of the map"
            )
        return start_node, field

    def length_m(self, start_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> float:
        """Length [m] of the least-cost path from start to goal (the bid).

        Raises
        ------
        NoPath
            If either point is outside the map or not traversable, or the goal is unreachable.
        """
        start_node, field = self._pair(start_m, goal_m)
        return float(field.length_m[start_node])

    def cost(self, start_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> float:
        """Cost of the least-cost path from start to goal (raises NoPath like :meth:`length_m`)."""
        start_node, field = self._pair(start_m, goal_m)
        return field.path_cost(field.node_path(start_node))

    # -- paths ------------------------------------------------------------------------------
    def path(self, start_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> PlannedPath:
        """The least-cost path from start to goal, simplified by clearance-keeping shortcuts.

        Raises
        ------
        NoPath
            As :meth:`length_m`.
        """
        ends = self.nodes_at(np.vstack([np.reshape(start_m, 3), np.reshape(goal_m, 3)]))
        tree = self._search_from(int(ends[0]), int(ends[1]))
        if tree is not None:
            # The start's bounded search reached the goal (the agent bid from here).
            nodes = tree.node_path(int(ends[1]))
            length = path_length_m(self.graph, nodes)
            cost = float(tree.cost[nodes[-1]])
        else:
            start_node, field = self._pair(start_m, goal_m)
            nodes = field.node_path(start_node)
            length = float(field.length_m[start_node])
            cost = field.path_cost(nodes)
        vm = self.voxel_map
        start = np.asarray(start_m, dtype=float).reshape(3)
        goal = np.asarray(goal_m, dtype=float).reshape(3)
        to_idx = 1.0 / vm.resolution_m
        pts_idx = simplify(
            self.graph, nodes, (start - vm.origin_m) * to_idx, (goal - vm.origin_m) * to_idx
        )
        pts = vm.origin_m + pts_idx * vm.resolution_m
        pts[0], pts[-1] = start, goal
        waypoints = tuple((float(x), float(y), float(z)) for x, y, z in pts)
        return PlannedPath(
            waypoints_m=waypoints,
            length_m=length,
            cost=cost,
            flown_length_m=polyline_length_m(pts),
        )
