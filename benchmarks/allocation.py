"""Benchmark: the reference assignment, a full auction round from cached fields, bundle insertion.

1. The reference LIP (``solve_assignment``: profit transform, idle-column padding, scipy's
   ``linear_sum_assignment``) at 5 x 25, 50 x 500 and 500 x 5000, 10 % of pairs forbidden.
   References in the same run: scipy on the raw dense cost matrix (forbidden pairs set to a big
   cost, no padding, no profit) and, where it finishes, networkx ``max_weight_matching`` on the
   same profits (its optimum is checked equal). The sparse solver of policy ``local`` is timed on
   the same matrices cut to each agent's 10 cheapest tasks.
2. A full ``run_round`` (policy reactive) at 50 agents x 500 tasks on a generated mine with the
   real planner, every task's cost-to-go field cached beforehand. Goal: <= 50 ms. References:
   the bid matrix asked of ``Planner.lengths_m`` once per task, and the same round on straight-
   line distances.
3. Bundle insertion of one new task among 50 agents holding 500 tasks. Goal: <= 100 ms. Timed
   on given lengths (the numpy marginal-cost computation over every insertion position) and with
   the bids read from the planner (the new task's field is computed then: it is new). Reference:
   the same marginal costs in a pure-Python loop over agents and positions.

Run: ``python benchmarks/allocation.py`` (fixed seeds; prints tables).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable

import numpy as np

from missionctl.allocation import (
    AgentState,
    EuclideanCostOracle,
    PlannerCostOracle,
    TaskState,
    make_policy,
    profit_matrix,
    run_round,
    solve_assignment,
    task_length_matrix,
)
from missionctl.allocation.bundle import best_insertion
from missionctl.allocation.fleet import Fleet
from missionctl.allocation.insertion import regret_insert
from missionctl.allocation.local import local_mask, solve_sparse_assignment
from missionctl.allocation.oracle import length_matrix
from missionctl.maps import FREE, generate_tunnels
from missionctl.planning import Planner
from missionctl.spec.model import AuctionSettings, RiskParams

SEED = 20261214
SIZES = ((5, 25), (50, 500), (500, 5000))
NX_MAX_TASKS = 500


def timed(fn: Callable[[], object], repeats: int) -> tuple[float, float, float]:
    """Median, min and max wall time [ms] of ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return statistics.median(times), min(times), max(times)


def row(*cells: object) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def ms(x: float) -> str:
    return f"{x:.2f}" if x < 10 else f"{x:.1f}"


def bench_assignment() -> None:
    import networkx as nx
    from scipy.optimize import linear_sum_assignment

    print("\n## assignment (reference LIP)")
    print(row("agents x tasks", "LIP ms", "raw dense scipy ms", "sparse k=10 ms", "networkx ms"))
    print(row("---", "---:", "---:", "---:", "---:"))
    rng = np.random.default_rng(SEED)
    for n, m in SIZES:
        costs = rng.uniform(1.0, 500.0, (n, m))
        costs[rng.random((n, m)) < 0.1] = np.inf
        reps = 20 if n * m <= 25_000 else 5
        lip = timed(lambda c=costs: solve_assignment(c), reps)
        raw = np.where(np.isfinite(costs), costs, 1e6)
        dense = timed(lambda r=raw: linear_sum_assignment(r), reps)
        sparse_costs = np.where(local_mask(costs, radius_m=None, k_nearest=10), costs, np.inf)
        sparse = timed(lambda c=sparse_costs: solve_sparse_assignment(c), reps)
        dense_of_sparse = solve_assignment(sparse_costs).objective
        assert abs(solve_sparse_assignment(sparse_costs).objective - dense_of_sparse) < 1e-6
        nx_cell = "-"
        if m <= NX_MAX_TASKS:
            rho = profit_matrix(costs)
            graph = nx.Graph()
            rows, cols = np.nonzero(np.isfinite(rho))
            graph.add_weighted_edges_from(
                (("a", int(i)), ("t", int(j)), float(rho[i, j]))
                for i, j in zip(rows, cols, strict=True)
            )
            t = time.perf_counter()
            matching = nx.max_weight_matching(graph)
            nx_ms = (time.perf_counter() - t) * 1e3
            value = sum(graph[u][v]["weight"] for u, v in matching)
            assert abs(value - solve_assignment(costs).objective) < 1e-6, (value, n, m)
            nx_cell = f"{ms(nx_ms)} (1 run, same optimum)"
        print(row(f"{n} x {m}", ms(lip[0]), ms(dense[0]), ms(sparse[0]), nx_cell))


def free_points(vm: object, rng: np.random.Generator, n: int) -> np.ndarray:
    idx = np.argwhere(vm.state == FREE)  # type: ignore[attr-defined]
    return vm.index_to_world(idx[rng.choice(len(idx), n, replace=False)])  # type: ignore[attr-defined]


def bench_round_and_insertion() -> None:
    rng = np.random.default_rng(SEED)
    vm = generate_tunnels(seed=7)  # the field demo's mine: 120 x 60 x 8 m at 0.5 m
    t = time.perf_counter()
    planner = Planner(vm, RiskParams())
    graph_ms = (time.perf_counter() - t) * 1e3
    n_agents, n_tasks = 50, 500
    pts = free_points(vm, rng, n_agents + n_tasks + 20)
    agents = [AgentState(f"a{i}", tuple(map(float, pts[i]))) for i in range(n_agents)]
    tasks = [
        TaskState(f"t{j}", tuple(map(float, pts[n_agents + j])), dwell_s=5.0)
        for j in range(n_tasks)
    ]
    spare = [tuple(map(float, p)) for p in pts[n_agents + n_tasks :]]
    oracle = PlannerCostOracle(planner)
    t = time.perf_counter()
    for task in tasks:
        planner.field(task.location_m)
    cache_s = time.perf_counter() - t
    print(
        f"\nmap {vm.shape} voxels, {int((vm.state == FREE).sum())} free; graph {graph_ms:.0f} ms;"
        f" {n_tasks} fields cached in {cache_s:.1f} s ({cache_s / n_tasks * 1e3:.1f} ms each)"
    )

    print("\n## full round, 50 agents x 500 tasks, bids from cached fields")
    print(row("what", "median ms", "min ms", "max ms"))
    print(row("---", "---:", "---:", "---:"))
    reactive = make_policy(AuctionSettings(policy="reactive"))
    local = make_policy(AuctionSettings(policy="local", k_nearest=10))
    starts = np.array([a.position_m for a in agents])
    cases: list[tuple[str, Callable[[], object], int]] = [
        (
            "run_round reactive (planner bids)",
            lambda: run_round(agents, tasks, reactive, oracle),
            20,
        ),
        (
            "run_round local k=10 (planner bids)",
            lambda: run_round(agents, tasks, local, oracle),
            20,
        ),
        ("  of which: bid matrix (oracle)", lambda: length_matrix(oracle, agents, tasks), 20),
        (
            "ref: bid matrix by Planner.lengths_m per task",
            lambda: [planner.lengths_m(starts, t.location_m) for t in tasks],
            20,
        ),
        (
            "ref: run_round reactive, straight-line bids",
            lambda: run_round(agents, tasks, reactive, EuclideanCostOracle()),
            20,
        ),
    ]
    for name, fn, reps in cases:
        med, lo, hi = timed(fn, reps)
        print(row(name, ms(med), ms(lo), ms(hi)))

    # Queues: 50 agents holding the 500 tasks (built once, by the bundle policy's regret
    # insertion under the makespan objective, no local search).
    D = task_length_matrix(oracle, tasks)
    L = length_matrix(oracle, agents, tasks)
    fleet = Fleet.make(L, D)
    t = time.perf_counter()
    queues, _ = regret_insert(fleet, [[] for _ in range(n_agents)], range(n_tasks))
    build_s = time.perf_counter() - t
    held = sorted(len(q) for q in queues)
    print(
        f"\nqueues built by regret insertion in {build_s:.2f} s; tasks per agent "
        f"min {held[0]}, median {held[len(held) // 2]}, max {held[-1]}"
    )
    for objective in ("makespan", "distance"):
        settings = AuctionSettings(policy="bundle", objective=objective)
        bundle_round = make_policy(settings)
        med, lo, hi = timed(lambda p=bundle_round: run_round(agents, tasks, p, oracle), 3)
        print(
            f"first bundle round, objective {objective} (regret insertion, then the search "
            f"within plan_budget_ms = {settings.plan_budget_ms:.0f} ms of CPU), 50 x 500: "
            f"median {med:.0f} ms"
        )

    print("\n## bundle insertion of one new task, 50 agents holding 500 tasks")
    print(row("what", "median ms", "min ms", "max ms"))
    print(row("---", "---:", "---:", "---:"))
    new_col = n_tasks  # the new task is appended as index n_tasks
    big_D = np.zeros((n_tasks + 1, n_tasks + 1))
    big_D[:n_tasks, :n_tasks] = D
    big_L = np.zeros((n_agents, n_tasks + 1))
    big_L[:, :n_tasks] = L
    new_task = TaskState("new", spare[0])
    big_D[:n_tasks, new_col] = oracle.tasks_to_task(tasks, new_task)
    big_D[new_col, :n_tasks] = oracle.task_to_tasks(new_task, tasks)
    big_L[:, new_col] = oracle.agents_to_task(agents, new_task)
    scale = np.ones(n_agents)
    numpy_ins = timed(lambda: best_insertion(big_L, big_D, queues, new_col, scale), 50)
    got = best_insertion(big_L, big_D, queues, new_col, scale)

    def python_insertion() -> tuple[float, int, int]:
        best = (np.inf, -1, -1)
        for a, q in enumerate(queues):
            for p in range(len(q) + 1):
                before = big_L[a, new_col] if p == 0 else big_D[q[p - 1], new_col]
                after = big_D[new_col, q[p]] if p < len(q) else 0.0
                gone = 0.0
                if p < len(q):
                    gone = big_L[a, q[0]] if p == 0 else big_D[q[p - 1], q[p]]
                delta = before + after - gone
                if delta < best[0]:
                    best = (delta, a, p)
        return best

    ref = python_insertion()
    assert got is not None and (got.agent, got.position) == (ref[1], ref[2])
    python_ins = timed(python_insertion, 50)

    counter = iter(range(1, len(spare)))

    def with_planner() -> object:
        task = TaskState("new", spare[next(counter)])  # a new point: its field is computed
        col_in = oracle.tasks_to_task(tasks, task)
        col_out = oracle.task_to_tasks(task, tasks)
        big_D[:n_tasks, new_col] = col_in
        big_D[new_col, :n_tasks] = col_out
        big_L[:, new_col] = oracle.agents_to_task(agents, task)
        return best_insertion(big_L, big_D, queues, new_col, scale)

    planner_ins = timed(with_planner, len(spare) - 1)
    for name, (med, lo, hi) in [
        ("best_insertion, lengths given (numpy)", numpy_ins),
        ("with bids from the planner (new field + lookups)", planner_ins),
        ("ref: pure-Python loop, lengths given", python_ins),
    ]:
        print(row(name, ms(med), ms(lo), ms(hi)))


def main() -> None:
    bench_assignment()
    bench_round_and_insertion()


if __name__ == "__main__":
    main()
