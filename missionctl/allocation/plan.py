"""``missionctl plan``: one auction from a mission's start state, with the cost matrix behind it.

The plan covers the tasks available at t = 0 (``added_at_s == 0``); tasks the operator adds later
are listed as ``deferred``. Agents bid from their ``start_m``. For one-step policies the result is
the first round's awards; for queue policies (``bundle``, ``tour``) each agent's full queue with
its planned distance and makespan (straight flight along planned path lengths at cruise speed,
plus dwell times; no takeoff or landing).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from missionctl.allocation.oracle import CostOracle, PerAgentCostOracle, PlannerCostOracle
from missionctl.allocation.policy import make_policy
from missionctl.allocation.round import RoundResult, run_round
from missionctl.allocation.state import AgentState, TaskState, agent_state, capable, task_state
from missionctl.spec.model import Mission

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.maps.cache import MapCache
    from missionctl.maps.progress import Report

__all__ = ["Award", "PlanResult", "plan_mission", "planned_routes"]


@dataclass(frozen=True)
class Award:
    """One planned (agent, task): ``cost`` is the bid-unit cost of the leg that reaches the task
    (the agent's bid for a one-task award) and ``length_m`` that leg's path length."""

    agent: str
    task: str
    cost: float
    length_m: float


@dataclass(frozen=True)
class PlanResult:
    """A plan from a mission's start state (see the module docstring)."""

    mission: str
    policy: str
    bid: str
    agents: tuple[str, ...]
    tasks: tuple[str, ...]
    costs: np.ndarray
    awards: tuple[Award, ...]
    objective: str
    objective_value: float
    queues: dict[str, tuple[str, ...]] | None
    planned_distance_m: float | None
    planned_return_m: float | None
    planned_makespan_s: float | None
    deferred: tuple[str, ...]
    unassigned: tuple[str, ...]
    warnings: tuple[str, ...]

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` document: finite numbers only, ``null`` where no bid is possible."""
        doc: dict[str, Any] = {
            "mission": self.mission,
            "policy": self.policy,
            "bid": self.bid,
            "agents": list(self.agents),
            "tasks": list(self.tasks),
            "costs": [[_num(c) for c in row] for row in self.costs.tolist()],
            "awards": [
                {
                    "agent": a.agent,
                    "task": a.task,
                    "cost": _num(a.cost),
                    "length_m": _num(a.length_m),
                }
                for a in self.awards
            ],
            "objective": {"name": self.objective, "value": _num(self.objective_value)},
        }
        if self.queues is not None:
            doc["queues"] = {k: list(v) for k, v in self.queues.items()}
            doc["planned_distance_m"] = _num(self.planned_distance_m)
            doc["planned_return_m"] = _num(self.planned_return_m)
            doc["planned_makespan_s"] = _num(self.planned_makespan_s)
        doc["unassigned"] = list(self.unassigned)
        doc["deferred"] = list(self.deferred)
        doc["warnings"] = list(self.warnings)
        return doc


def _num(value: float | None) -> float | None:
    if value is None or not math.isfinite(value):
        return None
    return round(float(value), 6)


def plan_mission(
    mission: Mission,
    *,
    policy: str | None = None,
    radius_m: float | None = None,
    k_nearest: int | None = None,
    planner: Any = None,
    oracle: CostOracle | None = None,
    voxel_map: VoxelMap | None = None,
    cache: MapCache | None = None,
    report: Report | None = None,
) -> PlanResult:
    """Plan ``mission`` from its start state with ``policy`` (default: ``auction.policy``).

    Parameters
    ----------
    mission : Mission
        A loaded mission.
    policy : str, optional
        Override of ``auction.policy``.
    radius_m, k_nearest : optional
        Overrides of ``auction.radius_m`` and ``auction.k_nearest`` (local bidding).
    planner : missionctl.planning.Planner, optional
        A planner on the mission's map; built from ``mission.map`` if neither this nor ``oracle``
        is given.
    oracle : CostOracle, optional
        Path lengths to use instead of a planner (tests).
    voxel_map : VoxelMap, optional
        The mission's map, already loaded; by default loaded from ``mission.map``. Each agent
        bids from the planner of its own flight ceiling (:mod:`missionctl.maps.ceiling`).
    cache : MapCache, optional
        The map cache to find (and keep) the map and its planner graphs in.
    report : callable(stage, fraction), optional
        Progress of loading the map and building the planners.

    Raises
    ------
    MapError
        If the map cannot be loaded.
    AllocationError
        If the auction settings are unusable for the policy.
    """
    settings = mission.auction
    overrides = {"policy": policy, "radius_m": radius_m, "k_nearest": k_nearest}
    given = {k: v for k, v in overrides.items() if v is not None}
    if given:
        settings = replace(settings, **given)  # type: ignore[arg-type]
    chosen = make_policy(settings)
    map_warnings: tuple[str, ...] = ()
    if oracle is None:
        if planner is None:
            from missionctl.maps.loading import load_mission_map
            from missionctl.planning import fleet_planners

            if voxel_map is None:
                voxel_map = load_mission_map(mission, cache=cache, report=report)
            if voxel_map.labelling is not None:
                map_warnings = voxel_map.labelling.warnings
            fleet = fleet_planners(mission, voxel_map, cache=cache, report=report)
            planner = fleet.map_planner
            oracle = PerAgentCostOracle(fleet.by_agent, planner)
        else:
            oracle = PlannerCostOracle(planner)
    agents = [agent_state(a) for a in mission.agents]
    now = [t for t in mission.tasks if t.added_at_s <= 0]
    tasks = [task_state(t) for t in now]
    deferred = tuple(t.id for t in mission.tasks if t.added_at_s > 0)
    result = run_round(agents, tasks, chosen, oracle, preempt=False)
    awards, distance, home, makespan = planned_routes(result, agents, tasks, oracle)
    return PlanResult(
        mission=mission.name,
        policy=chosen.name,
        bid=settings.bid,
        agents=result.agents,
        tasks=result.announced,
        costs=result.bids,
        awards=awards,
        objective=result.objective,
        objective_value=result.value,
        queues=dict(result.awards) if chosen.plans_queues else None,
        planned_distance_m=distance if chosen.plans_queues else None,
        planned_return_m=home if chosen.plans_queues else None,
        planned_makespan_s=makespan if chosen.plans_queues else None,
        deferred=deferred,
        unassigned=result.unassigned,
        warnings=map_warnings + _warnings(mission, result, agents, tasks, planner),
    )


def planned_routes(
    result: RoundResult,
    agents: list[AgentState],
    tasks: list[TaskState],
    oracle: CostOracle,
) -> tuple[tuple[Award, ...], float, float, float]:
    """Every award with its leg; the planned length to the tasks and home [m]; the latest finish.

    An agent with a home (``AgentState.home_m``) flies back there after its queue; its finish
    is then when it is home [s].
    """
    by_id = {t.id: t for t in tasks}
    awards: list[Award] = []
    total = home_total = makespan = 0.0
    for i, agent in enumerate(agents):
        finish = 0.0
        prev: TaskState | None = None
        for tid in result.awards[agent.name]:
            task = by_id[tid]
            if prev is None:
                length = float(result.lengths_m[i, result.announced.index(tid)])
            else:
                length = oracle.task_to_task(prev, task)
            awards.append(Award(agent.name, tid, length * float(result.scale[i]), length))
            total += length
            finish += length / agent.speed_mps + task.dwell_s
            prev = task
        if agent.home_m is not None and prev is not None:
            back = oracle.task_to_task(prev, TaskState(f"{agent.name} home", agent.home_m))
            if math.isfinite(back):
                home_total += back
                finish += back / agent.speed_mps
        makespan = max(makespan, finish)
    return tuple(awards), total, home_total, makespan


def _warnings(
    mission: Mission,
    result: RoundResult,
    agents: list[AgentState],
    tasks: list[TaskState],
    planner: Any,
) -> tuple[str, ...]:
    """Every start or task point that cannot be used (the lines ``validate`` and ``run`` print),
    then why an agent with a good start cannot bid at all, or a good task has no bidder."""
    out: list[str] = []
    bad_agents: set[int] = set()
    bad_tasks: set[int] = set()
    voxel_map = getattr(planner, "voxel_map", None)
    if voxel_map is not None:
        from missionctl.maps.pointcheck import bad_points, located_lines, mission_points

        bad = bad_points(voxel_map, mission_points(mission, voxel_map))
        out += located_lines(bad, mission.source)
        for p, _ in bad:
            if p.field is not None:
                (bad_agents if p.field[0] == "agents" else bad_tasks).add(int(p.field[1]))
    bad_ids = {mission.tasks[i].id for i in bad_tasks}
    lengths = result.lengths_m
    allowed = capable(agents, tasks)
    for i, agent in enumerate(agents):
        if tasks and i not in bad_agents and not np.isfinite(lengths[i]).any():
            out.append(
                f"agent {agent.name!r} bids on no task: none it can do is reachable from its start"
            )
    for j, task in enumerate(tasks):
        if np.isfinite(lengths[:, j]).any() or task.id in bad_ids:
            continue
        if not allowed[:, j].any():
            out.append(f"task {task.id!r} requires {task.requires!r}, which no agent has")
        else:
            out.append(
                f"task {task.id!r} has no bid: no agent that can do it reaches it from its start"
            )
    return tuple(out)
