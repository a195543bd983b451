"""Benchmark: how near the routing optimum the queue policies plan, on every reference scenario.

For each reference scenario (the field demo and the three generated cave examples of
``examples/``, and the real LTU cave (i), (ii) and GM-KUM field experiments of
``benchmarks/reference_experiments.py``; cave (iii) starts as (i)), the start state's tasks are
planned on the mission's own cost matrices (the real planner's path lengths, each agent's way
home, dwell times, speeds and capabilities) by:

- ``reactive``: played out round by round on planned values (``missionctl.allocation.playout``),
  since one reactive round awards one task per agent;
- ``bundle``: its first round at the default ``auction.plan_budget_ms``;
- ``routing``: its first round (the bundle plan polished by OR-Tools within the budget);
- OR-Tools alone, from its own first solution, for the same budget and for 60 s: the reference.

Every plan is scored by the same objective (``objective: makespan``: the latest finish, home
again, then the distance). The lower bounds are a makespan bound (every task's best agent flies
there, dwells and flies home; and the fleet's total work shared by all agents) and the least
total distance of any plan, from a MILP (``scipy.optimize.milp``: open paths from the agents'
starts through every task to a home, subtours cut by Miller-Tucker-Zemlin; agents' identities
relaxed, so it bounds every plan), with its proven dual bound when its time limit ends it.

It also prints the lower bound on the mission's duration for the two field scenarios (the
paper's bundle-vs-reactive ratio of issue 16).

Run: ``python benchmarks/allocation_quality.py [--seconds 60]`` from the repository root
(7 x 60 s of OR-Tools plus the MILPs: about ten minutes).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from missionctl.allocation import (
    PlannerCostOracle,
    agent_state,
    make_policy,
    playout,
    task_state,
)
from missionctl.allocation.bundle import plan_queues
from missionctl.allocation.fleet import Fleet, Plan
from missionctl.allocation.ortools_model import solve_routing
from missionctl.allocation.problem import RoundFleet, round_fleet
from missionctl.allocation.round import round_problem
from missionctl.maps import load_map
from missionctl.maps.loading import load_mission_map
from missionctl.planning import Planner
from missionctl.spec import MapSpec, Mission, load_mission

ROOT = Path(__file__).resolve().parents[1]
#: ``routing``'s per-round budget here [ms]: OR-Tools needs about a second to improve on the
#: bundle plan at 5 x 25 (at the default 200 ms it rarely does).
ROUTING_MS = 1000.0
EXAMPLES = {
    "field demo": ROOT / "examples" / "field_demo" / "mission.yaml",
    "cave s1": ROOT / "examples" / "cave" / "scenario_1.yaml",
    "cave s2": ROOT / "examples" / "cave" / "scenario_2.yaml",
    "cave s3": ROOT / "examples" / "cave" / "scenario_3.yaml",
}


def reference_scenarios() -> dict[str, tuple[Mission, Any, Planner]]:
    """Every reference scenario: its mission, map and planner."""
    import reference_experiments as ref  # the real-map scenarios, from this folder

    out: dict[str, tuple[Mission, Any, Planner]] = {}
    for label, path in EXAMPLES.items():
        mission = load_mission(path)
        vm = load_mission_map(mission)
        out[label] = (mission, vm, Planner(vm, mission.map.risk))
    cave, mine = load_map(MapSpec(file=ref.CAVE)), load_map(MapSpec(file=ref.MINE))
    cave_planner, mine_planner = Planner(cave, MapSpec().risk), Planner(mine, MapSpec().risk)
    caves = ref.cave_scenarios(cave)
    out["LTU (i)"] = (caves["cave (i)"], cave, cave_planner)
    out["LTU (ii)"] = (caves["cave (ii)"], cave, cave_planner)
    out["GM-KUM field"] = (ref.field_scenario(mine), mine, mine_planner)
    return out


def start_round(mission: Mission, planner: Planner, policy: str = "bundle") -> tuple[Any, Any]:
    """The first round of ``policy`` from the mission's start state: (problem, its fleet)."""
    settings = dataclasses.replace(mission.auction, policy=policy, objective="makespan")
    oracle = PlannerCostOracle(planner)
    agents = [agent_state(a) for a in mission.agents]
    tasks = [task_state(t) for t in mission.tasks if t.added_at_s <= 0]
    problem = round_problem(agents, tasks, make_policy(settings), oracle)
    return problem, round_fleet(problem)


def makespan_bound(fleet: Fleet) -> float:
    """No plan ends before its hardest task is done and its agent home, or before the fleet's
    least total work (each task's cheapest way in, its dwell, the cheapest way home) shared
    evenly by every agent."""
    one = fleet.ready[:, None] + (fleet.starts + fleet.home) / fleet.speed[:, None]
    one = np.where(fleet.allowed, one + fleet.dwell[None, :], np.inf)
    hardest = float(one.min(axis=0).max(initial=0.0))
    v = float(fleet.speed.max())
    inner = np.where(np.eye(len(fleet.dwell), dtype=bool), np.inf, fleet.D)
    into = np.minimum(inner.min(axis=0, initial=np.inf), fleet.starts.min(axis=0))
    work = float((into / v + fleet.dwell).sum()) + float(fleet.home_now.min(initial=0.0)) / v
    return max(hardest, work / fleet.n_agents)


def distance_bound(
    fleet: Fleet, heads: tuple[int | None, ...], seconds: float
) -> tuple[float, bool]:
    """The least total distance of any plan [m] (a MILP), and whether it was proven optimal."""
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import lil_matrix

    A, n = fleet.starts.shape
    big = 1e7
    # Variables: y[a, j] start->task, x[i, j] task->task, z[i, a] task->end, w[a] start->end,
    # u[j] MTZ order.
    ny, nx, nz, nw = A * n, n * n, n * A, A
    off_x, off_z, off_w, off_u = ny, ny + nx, ny + nx + nz, ny + nx + nz + nw
    nv = off_u + n

    def finite(v: np.ndarray) -> np.ndarray:
        return np.where(np.isfinite(v), v, big)

    c = np.zeros(nv)
    c[:ny] = finite(np.where(fleet.allowed, fleet.starts, np.inf)).ravel()
    dd = finite(fleet.D.copy())
    np.fill_diagonal(dd, big)
    c[off_x:off_z] = dd.ravel()
    c[off_z:off_w] = finite(fleet.home.T).ravel()
    c[off_w:off_u] = fleet.home_now
    rows: list[tuple[dict[int, float], float, float]] = []
    for j in range(n):  # in-degree and out-degree of every task
        rows.append(
            (
                {
                    **{a * n + j: 1.0 for a in range(A)},
                    **{off_x + i * n + j: 1.0 for i in range(n)},
                },
                1,
                1,
            )
        )
        rows.append(
            (
                {
                    **{off_x + j * n + k: 1.0 for k in range(n)},
                    **{off_z + j * A + a: 1.0 for a in range(A)},
                },
                1,
                1,
            )
        )
    for a in range(A):
        rows.append(({**{a * n + j: 1.0 for j in range(n)}, off_w + a: 1.0}, 1, 1))
        rows.append(({**{off_z + i * A + a: 1.0 for i in range(n)}, off_w + a: 1.0}, 1, 1))
        if heads[a] is not None:
            rows.append(({a * n + int(heads[a]): 1.0}, 1, 1))
    for i in range(n):  # MTZ: u_i - u_j + n x_ij <= n - 1
        for j in range(n):
            if i != j:
                rows.append(
                    ({off_u + i: 1.0, off_u + j: -1.0, off_x + i * n + j: float(n)}, -np.inf, n - 1)
                )
    M = lil_matrix((len(rows), nv))
    lo, hi = np.empty(len(rows)), np.empty(len(rows))
    for r, (coef, a_lo, a_hi) in enumerate(rows):
        for k, v in coef.items():
            M[r, k] = v
        lo[r], hi[r] = a_lo, a_hi
    lb = np.zeros(nv)
    ub = np.ones(nv)
    lb[off_u:], ub[off_u:] = 1.0, float(n)
    integrality = np.ones(nv)
    integrality[off_u:] = 0
    res = milp(
        c,
        constraints=[LinearConstraint(M.tocsr(), lo, hi)],
        integrality=integrality,
        bounds=Bounds(lb, ub),
        options={"time_limit": seconds},
    )
    bound = res.mip_dual_bound if res.mip_dual_bound is not None else np.nan
    return float(bound), res.status == 0


def distance_m(fleet: Fleet, plan: Plan) -> float:
    """Total path length of a plan, the way home included [m]."""
    return float(fleet.lengths(plan).sum())


def queues_to_plan(rf: RoundFleet, queues: dict[str, tuple[str, ...]]) -> Plan:
    index = {t.id: k for k, t in enumerate(rf.tasks)}
    plan = rf.empty_plan()
    for a, agent in enumerate(rf.agents):
        plan[a] += [index[t] for t in queues.get(agent.name, ())]
    return plan


def mission_duration_bound(mission: Mission, planner: Planner) -> tuple[float, str]:
    """A lower bound on the dry-run duration of ``mission`` under any allocation [s].

    Every task must be reached by an agent that may take it, dwelt at, and after the last task
    its agent waits ``idle_timeout_s`` and flies home: task j bounds the mission by its cheapest
    ``takeoff + flight to it + dwell + idle timeout + flight home + landing`` (flight along the
    path the agent would fly, at cruise speed), and a task added at ``t`` by ``t + dwell +
    idle timeout + flight home + landing`` (an agent may at best be at it already).
    """
    idle = mission.default_behaviour.idle_timeout_s
    best, which = 0.0, ""
    for task in mission.tasks:
        cands = []
        for a in mission.agents:
            if task.requires is not None and task.requires not in a.capabilities:
                continue
            climb = a.takeoff_height_m / a.vertical_speed_mps
            back = planner.path(task.location_m, a.start_m).flown_length_m / a.speed_mps
            if task.added_at_s > 0:
                cands.append(task.added_at_s + task.dwell_s + idle + back + climb)
            else:
                there = planner.path(a.start_m, task.location_m).flown_length_m / a.speed_mps
                cands.append(2 * climb + there + task.dwell_s + idle + back)
        if cands and min(cands) > best:
            best, which = min(cands), task.id
    return best, which


def _ratio(fleet: Fleet, plan: Plan, ref: Plan) -> tuple[str, float]:
    """``makespan / distance`` of ``plan`` relative to ``ref``, and the larger of the two."""
    m = fleet.makespan(plan) / fleet.makespan(ref)
    d = distance_m(fleet, plan) / distance_m(fleet, ref)
    return f"{m:.3f} / {d:.3f}", max(m, d)


def _row(cells: list[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="OR-Tools reference budget")
    parser.add_argument("--milp-seconds", type=float, default=60.0, help="MILP time limit")
    args = parser.parse_args(argv)
    scenarios = reference_scenarios()
    header = [
        "scenario",
        "agents x tasks",
        "reactive s / m",
        "bundle s / m",
        f"routing ({ROUTING_MS / 1000:g} s) s / m",
        f"OR-Tools {_ms_label(0.2)} s / m",
        f"OR-Tools {args.seconds:.0f} s: s / m",
        "bound: s / m",
        "bundle / OR",
        "routing / OR",
        "bundle round ms (CPU / wall)",
    ]
    print(f"## Allocation quality (objective makespan), OR-Tools reference {args.seconds:.0f} s\n")
    print(_row(header))
    print(_row(["---"] * len(header)))
    worst = {"bundle": 0.0, "routing": 0.0}
    for label, (mission, _vm, planner) in scenarios.items():
        problem, rf = start_round(mission, planner)
        fleet = rf.fleet
        n_agents, n = fleet.starts.shape
        settings = dataclasses.replace(mission.auction, policy="reactive")
        agents = list(problem.agents)
        tasks = [task_state(t) for t in mission.tasks if t.added_at_s <= 0]
        react = playout(agents, tasks, make_policy(settings), problem.oracle)
        cpu, wall = [], []
        for _ in range(3):
            t0, c0 = time.perf_counter(), time.thread_time()
            got = plan_queues(rf, objective="makespan", budget_ms=mission.auction.plan_budget_ms)
            cpu.append((time.thread_time() - c0) * 1e3)
            wall.append((time.perf_counter() - t0) * 1e3)
        bundle = got.plan
        rsettings = dataclasses.replace(
            mission.auction, policy="routing", objective="makespan", plan_budget_ms=ROUTING_MS
        )
        routing = queues_to_plan(rf, make_policy(rsettings).allocate(problem).queues)
        every = list(range(len(rf.tasks)))
        short = solve_routing(fleet, every, initial=None, time_limit_s=0.2, heads=list(rf.heads))
        ref = solve_routing(
            fleet, every, initial=None, time_limit_s=args.seconds, heads=list(rf.heads)
        )
        ms_bound = makespan_bound(fleet)
        d_bound, proven = distance_bound(fleet, rf.heads, args.milp_seconds)

        def cell(plan: Plan, fleet: Fleet = fleet) -> str:
            return f"{fleet.makespan(plan):.1f} / {distance_m(fleet, plan):.0f}"

        b_txt, b_worst = _ratio(fleet, bundle, ref.plan)
        r_txt, r_worst = _ratio(fleet, routing, ref.plan)
        worst["bundle"] = max(worst["bundle"], b_worst)
        worst["routing"] = max(worst["routing"], r_worst)
        react_cell = f"{react.makespan_s:.1f} / {react.distance_m + react.return_m:.0f}"
        bound_cell = f"{ms_bound:.1f} / {d_bound:.0f}{'' if proven else ' (dual)'}"
        print(
            _row(
                [
                    label,
                    f"{n_agents} x {n}",
                    react_cell,
                    cell(bundle),
                    cell(routing),
                    cell(short.plan),
                    cell(ref.plan),
                    bound_cell,
                    b_txt,
                    r_txt,
                    f"{statistics.median(cpu):.0f} / {statistics.median(wall):.0f}",
                ]
            ),
            flush=True,
        )
    print(
        f"\nworst ratio to OR-Tools {args.seconds:.0f} s over makespan and distance: bundle "
        f"{worst['bundle']:.3f}, routing {worst['routing']:.3f} (goals: 1.05 and 1.01)"
    )
    print("\n## Mission duration bound (dry run, any allocation)\n")
    for label in ("field demo", "GM-KUM field"):
        mission, _vm, planner = scenarios[label]
        bound, task = mission_duration_bound(mission, planner)
        print(f"- {label}: at least {bound:.1f} s (task {task})")
    return 0


def _ms_label(seconds: float) -> str:
    return f"{seconds:g}"


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
