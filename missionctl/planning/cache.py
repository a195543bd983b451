"""Planners from the map cache: the graph (with its risk rates) is built once per map and kept.

The graph's key (:func:`graph_key`) is the map's content (its state, origin and resolution), the
risk parameters, the reach into unknown space, the ceiling in whole voxels and the planning
code, so two missions over the same map share it however the map was loaded. A planner made
here keeps its cost-to-go fields in the cache too (entries of kind ``field``, keyed by the
graph's key and the goal node), so the next run's bids and checks read them instead of
running Dijkstra again.

:func:`fleet_planners` gives each agent of a mission the planner of its own flight ceiling
(agents with the same ceiling share one), and the map's planner for task-to-task lengths.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from missionctl.maps.cache import MapCache, cache_key, code_fingerprint
from missionctl.maps.ceiling import ceiling_voxels, effective_ceiling_m
from missionctl.maps.progress import Report
from missionctl.maps.voxelmap import VoxelMap
from missionctl.planning.graph import VoxelGraph, build_graph
from missionctl.planning.planner import DEFAULT_UNKNOWN_REACH_M, Planner
from missionctl.spec.model import Mission, RiskParams

__all__ = ["FleetPlanners", "cached_graph", "fleet_planners", "graph_key", "make_planner"]

_GRAPH_CODE = (
    "missionctl.maps.ceiling",
    "missionctl.maps.freespace",
    "missionctl.maps.risk",
    "missionctl.planning.graph",
)


def graph_key(
    voxel_map: VoxelMap, risk: RiskParams, unknown_reach_m: float, ceiling_m: float | None
) -> str:
    """The content address of the graph of this map and these settings."""
    whole = None if ceiling_m is None else ceiling_voxels(voxel_map, ceiling_m)
    return cache_key(
        "graph",
        code_fingerprint(_GRAPH_CODE),
        np.ascontiguousarray(voxel_map.state).data,
        list(voxel_map.shape),
        [float(v) for v in voxel_map.origin_m],
        voxel_map.resolution_m,
        risk,
        float(unknown_reach_m),
        whole,
    )


def _graph_arrays(graph: VoxelGraph) -> dict[str, np.ndarray]:
    m = graph.matrix
    return {
        "voxels": graph.voxels,
        "rate": graph.rate,
        "data": m.data,  # type: ignore[attr-defined]
        "indices": m.indices,  # type: ignore[attr-defined]
        "indptr": m.indptr,  # type: ignore[attr-defined]
    }


def _graph_from(arrays: Mapping[str, np.ndarray], voxel_map: VoxelMap) -> VoxelGraph | None:
    from scipy.sparse import csr_matrix

    try:
        voxels = np.asarray(arrays["voxels"], dtype=np.int64)
        n = len(voxels)
        rate = np.asarray(arrays["rate"], dtype=np.float32)
        indptr = np.asarray(arrays["indptr"])
        if rate.shape != (n,) or indptr.shape != (n + 1,):
            return None
        if n and (voxels.min() < 0 or voxels.max() >= voxel_map.state.size):
            return None
        matrix = csr_matrix((arrays["data"], arrays["indices"], indptr), shape=(n, n))
        matrix.check_format(full_check=True)
    except (KeyError, ValueError, TypeError, IndexError):
        return None  # nonsense content under a valid header: rebuild
    coords = np.stack(np.unravel_index(voxels, voxel_map.shape), axis=1).astype(np.int32)
    return VoxelGraph(
        shape=voxel_map.shape,
        resolution_m=voxel_map.resolution_m,
        voxels=voxels,
        coords=coords,
        rate=rate,
        matrix=matrix,
    )


def cached_graph(
    voxel_map: VoxelMap,
    risk: RiskParams,
    *,
    unknown_reach_m: float = DEFAULT_UNKNOWN_REACH_M,
    ceiling_m: float | None = None,
    cache: MapCache | None = None,
    report: Report | None = None,
) -> VoxelGraph:
    """The planner's graph, from the cache when it holds it, else built (and stored)."""
    return _graph_and_key(voxel_map, risk, unknown_reach_m, ceiling_m, cache, report)[0]


def _graph_and_key(
    voxel_map: VoxelMap,
    risk: RiskParams,
    unknown_reach_m: float,
    ceiling_m: float | None,
    cache: MapCache | None,
    report: Report | None,
) -> tuple[VoxelGraph, str | None]:
    if cache is None:
        built = build_graph(
            voxel_map, risk, unknown_reach_m=unknown_reach_m, ceiling_m=ceiling_m, report=report
        )
        return built, None
    key = graph_key(voxel_map, risk, unknown_reach_m, ceiling_m)
    arrays = cache.load("graph", key)
    found = None if arrays is None else _graph_from(arrays, voxel_map)
    if found is not None:
        return found, key
    built = build_graph(
        voxel_map, risk, unknown_reach_m=unknown_reach_m, ceiling_m=ceiling_m, report=report
    )
    cache.store("graph", key, _graph_arrays(built))
    return built, key


def make_planner(
    voxel_map: VoxelMap,
    risk: RiskParams | None = None,
    *,
    ceiling_m: float | None = None,
    cache: MapCache | None = None,
    report: Report | None = None,
) -> Planner:
    """A :class:`Planner` whose graph, and cost-to-go fields, come from the cache when they can."""
    risk = risk if risk is not None else RiskParams()
    graph, key = _graph_and_key(voxel_map, risk, DEFAULT_UNKNOWN_REACH_M, ceiling_m, cache, report)
    return Planner(voxel_map, risk, ceiling_m=ceiling_m, graph=graph, cache=cache, graph_key=key)


@dataclass(frozen=True)
class FleetPlanners:
    """The planners of a mission: the map's (its ceiling) and each agent's (its own ceiling)."""

    map_planner: Planner
    by_agent: dict[str, Planner]


def fleet_planners(
    mission: Mission,
    voxel_map: VoxelMap,
    *,
    cache: MapCache | None = None,
    report: Report | None = None,
) -> FleetPlanners:
    """One planner per distinct flight ceiling among the map and the agents."""
    planners: dict[float | None, Planner] = {}

    def planner(ceiling: float | None) -> Planner:
        if ceiling not in planners:
            planners[ceiling] = make_planner(
                voxel_map, mission.map.risk, ceiling_m=ceiling, cache=cache, report=report
            )
        return planners[ceiling]

    map_planner = planner(effective_ceiling_m(voxel_map, mission.map))
    by_agent = {
        a.name: planner(effective_ceiling_m(voxel_map, mission.map, a)) for a in mission.agents
    }
    return FleetPlanners(map_planner, by_agent)
