"""The fleet's routing problem as an OR-Tools vehicle-routing model, solved by guided local search.

The model is built from the same :class:`~missionctl.allocation.fleet.Fleet` arrays as the
``bundle`` search, so both optimize one objective:

- one vehicle per agent, from its own start node to its own end node: the agent's home (lengths
  ``home``), or a free end for an open route (zero lengths);
- arc costs per vehicle: length times the agent's bid scale;
- a time dimension with per-vehicle transits ``length / speed + dwell`` (the dwell of the task
  arrived at), starting at 0; ``objective: makespan`` puts :data:`~missionctl.allocation.fleet.
  MAKESPAN_WEIGHT` on its global span (the latest end), and ``objective: distance`` puts a soft
  upper bound at ``cap_s`` on every vehicle's end, with the same penalty as the ``bundle`` search;
- capabilities and reachability as the vehicles allowed at a node. OR-Tools 9.15's Python
  ``SetAllowedVehiclesForIndex`` does not restrict anything, so the other vehicles are removed
  from the node's ``VehicleVar`` domain instead;
- a task in execution fixed as its vehicle's first visit.

Integer arithmetic: lengths and costs in thousandths (of a metre or a bid unit), times in
milliseconds. The plan OR-Tools returns is scored again with the exact objective.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from missionctl.allocation.fleet import PENALTY, Fleet, Plan

__all__ = ["OrToolsResult", "solve_routing"]

_SCALE = 1000.0
#: An arc that may not be used (unreachable) costs this, in thousandths.
_FORBIDDEN = 10**12


@dataclass(frozen=True)
class OrToolsResult:
    """OR-Tools' plan, whether it found one, and the wall time it took [s]."""

    plan: Plan
    solved: bool
    wall_s: float


def _int_matrix(values: np.ndarray) -> list[list[int]]:
    out = np.where(np.isfinite(values), np.round(values * _SCALE), _FORBIDDEN)
    return np.minimum(out, _FORBIDDEN).astype(np.int64).tolist()


def solve_routing(
    fleet: Fleet,
    tasks: list[int],
    *,
    initial: Plan | None,
    time_limit_s: float,
    heads: list[int | None] | None = None,
) -> OrToolsResult:
    """Route ``tasks`` (indices into the fleet's matrices) with OR-Tools within ``time_limit_s``.

    ``initial`` (queues of task indices, heads first) seeds the search; without it, or if it
    is rejected, OR-Tools builds its own first solution (path cheapest arc). Tasks no agent may
    take are left out. ``heads[a]`` is agent ``a``'s task in execution (first in its queue).
    """
    # Imported here: OR-Tools (and the protobuf runtime it loads) costs a second of start-up.
    from ortools.constraint_solver import pywrapcp
    from ortools.constraint_solver import routing_enums_pb2 as enums

    t0 = time.perf_counter()
    n_agents = fleet.n_agents
    heads = heads if heads is not None else [None] * n_agents
    work = [t for t in tasks if fleet.allowed[:, t].any()]
    work += [h for h in heads if h is not None and h not in work]
    n = len(work)
    idx = np.asarray(work, dtype=np.int64)
    n_nodes = n + 2 * n_agents
    starts = [n + a for a in range(n_agents)]
    ends = [n + n_agents + a for a in range(n_agents)]
    manager = pywrapcp.RoutingIndexManager(n_nodes, n_agents, starts, ends)
    routing = pywrapcp.RoutingModel(manager)

    # Lengths between every pair of nodes for each agent: tasks, its start, its end.
    lengths = []
    for a in range(n_agents):
        L = np.full((n_nodes, n_nodes), np.inf)
        L[:n, :n] = fleet.D[np.ix_(idx, idx)]
        L[n + a, :n] = fleet.starts[a, idx]
        L[:n, n + n_agents + a] = fleet.home[a, idx]
        L[n + a, n + n_agents + a] = fleet.home_now[a]
        np.fill_diagonal(L, 0.0)
        lengths.append(L)
    cost_ids, time_ids = [], []
    dwell = np.concatenate([fleet.dwell[idx], np.zeros(2 * n_agents)])
    for a in range(n_agents):
        cost_ids.append(routing.RegisterTransitMatrix(_int_matrix(lengths[a] * fleet.scale[a])))
        minutes = lengths[a] / fleet.speed[a] + dwell[None, :]
        head = heads[a]
        if head is not None:
            # A task in execution: what is left of it (``ready`` holds the difference).
            k = work.index(head)
            minutes[n + a, k] = max(0.0, minutes[n + a, k] + fleet.ready[a])
        time_ids.append(routing.RegisterTransitMatrix(_int_matrix(minutes)))
        routing.SetArcCostEvaluatorOfVehicle(cost_ids[a], a)
    horizon = _FORBIDDEN
    routing.AddDimensionWithVehicleTransits(time_ids, 0, horizon, True, "time")
    clock = routing.GetDimensionOrDie("time")
    if fleet.weight:
        # Span cost per millisecond in thousandths of a bid unit equals weight per second.
        clock.SetGlobalSpanCostCoefficient(round(fleet.weight))
    if math.isfinite(fleet.cap_s):
        cap = round(fleet.cap_s * _SCALE)
        for a in range(n_agents):
            clock.SetCumulVarSoftUpperBound(routing.End(a), cap, int(PENALTY))
    for k, task in enumerate(work):
        node = manager.NodeToIndex(k)
        banned = [a for a in range(n_agents) if not fleet.allowed[a, task]]
        if banned:
            routing.VehicleVar(node).RemoveValues(banned)
    for a, head in enumerate(heads):
        if head is not None:
            node = manager.NodeToIndex(work.index(head))
            routing.VehicleVar(node).SetValues([a])
            routing.NextVar(routing.Start(a)).SetValues([node])

    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = enums.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = enums.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    params.time_limit.FromMilliseconds(max(1, int(time_limit_s * 1000)))
    solution = None
    if initial is not None:
        pos = {t: k for k, t in enumerate(work)}
        routes = [[pos[t] for t in q if t in pos] for q in initial]
        start = routing.ReadAssignmentFromRoutes(routes, True)
        if start is not None:
            solution = routing.SolveFromAssignmentWithParameters(start, params)
    if solution is None:
        solution = routing.SolveWithParameters(params)
    if solution is None:
        return OrToolsResult([[] for _ in range(n_agents)], False, time.perf_counter() - t0)
    plan: Plan = []
    for a in range(n_agents):
        route, i = [], solution.Value(routing.NextVar(routing.Start(a)))
        while not routing.IsEnd(i):
            route.append(int(idx[manager.IndexToNode(i)]))
            i = solution.Value(routing.NextVar(i))
        plan.append(route)
    return OrToolsResult(plan, True, time.perf_counter() - t0)
