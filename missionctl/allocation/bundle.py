"""Policy ``bundle``: per-agent task queues planned like a vehicle router, and kept between rounds.

Each round (see docs/allocation.md, "bundle"):

1. **The incumbent.** The agents' current queues (``AgentState.queue``) are the plan to beat;
   a task in execution stays fixed at the head of its queue. A queued task that is no longer
   announced leaves it; the announced tasks in no queue (new, or given back by a lost agent) are
   inserted by makespan-aware regret insertion (:mod:`missionctl.allocation.insertion`).
2. **The search.** From there, local search (relocate and or-opt, swap, 2-opt*, 2-opt) and,
   when the round brought a change, ruin and recreate (:mod:`missionctl.allocation.search`),
   under the plan objective of :mod:`missionctl.allocation.fleet`, within
   ``auction.plan_budget_ms`` of the planning thread's CPU time.
3. **Only better.** The result replaces the incumbent only if its objective is lower by
   :data:`REPLACE_THRESHOLD`; so a mission whose plan nothing disturbs flies its first plan,
   improved only where that is clearly worth it.

Objectives, by ``auction.objective`` (an agent's finish is when it is done: its route at cruise
speed, the dwell times of its queue, and the way home if it returns home):

- ``makespan``: the latest finish, times :data:`~missionctl.allocation.fleet.MAKESPAN_WEIGHT`,
  plus the total route cost in bid units, so that distance decides between plans that end as
  early;
- ``distance``: the total route cost among plans whose every finish is at most
  :data:`MAKESPAN_SLACK` above the makespan plan of the same round (found first, with half the
  budget). Distance alone chains tasks onto few agents and makes missions long.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from missionctl.allocation.fleet import Fleet, Layout, Plan
from missionctl.allocation.insertion import insert_prices, regret_insert
from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy
from missionctl.allocation.problem import RoundFleet, round_fleet
from missionctl.allocation.search import improve

__all__ = [
    "MAKESPAN_SLACK",
    "REPLACE_THRESHOLD",
    "SEARCH_UNCHANGED_MAX",
    "BundlePolicy",
    "Improver",
    "Insertion",
    "QueuePlan",
    "best_insertion",
    "iterations_for",
    "plan_queues",
    "search_improver",
]

#: ``objective: distance``: every finish may be at most this fraction above the makespan plan's.
MAKESPAN_SLACK = 0.05
#: Above this many tasks times agents, a round that brings no new task keeps the incumbent
#: without a search: there one descent costs more than the budget, and nothing changed but the
#: agents' progress along the plan.
SEARCH_UNCHANGED_MAX = 2500
#: A new plan replaces the incumbent only if its objective is lower by this fraction of it...
REPLACE_THRESHOLD = 0.02
#: ... and by at least this many seconds of makespan (``objective: makespan``) or bid units
#: (``distance``): the plan's model (path lengths at cruise speed) errs by a few seconds on a
#: real flight (climbs are slower, paths are smoothed), so a smaller gain may be no gain.
REPLACE_MIN_S = 3.0
REPLACE_MIN_COST = 10.0


def iterations_for(n_tasks: int, n_agents: int) -> int:
    """Ruin-and-recreate iterations for a round of ``n_tasks`` movable tasks and ``n_agents``.

    An iteration costs about ``n_tasks * n_agents``: 20 iterations at 5 x 25 (about 0.1 s of CPU
    on the reference machine, half the default budget, so that the budget does not end the
    search and the plan does not depend on the machine's speed), up to 30 for small rounds (an
    iteration costs at least about 3 ms there).
    """
    return max(4, min(30, 2500 // max(n_tasks * n_agents, 1)))


@dataclass(frozen=True)
class QueuePlan:
    """A round's queues and what the search did.

    ``fleet`` carries the objective the plan was judged by; ``replaced`` is False when the
    incumbent (with the new tasks inserted) was kept.
    """

    plan: Plan
    fleet: Fleet
    replaced: bool


#: How a queue policy improves a plan: ``(fleet, plan, iterations, deadline)`` -> a plan no worse
#: under ``fleet``'s objective; ``deadline`` is a :func:`time.thread_time` value.
Improver = Callable[[Fleet, Plan, int, float], Plan]


def search_improver(fleet: Fleet, plan: Plan, iterations: int, deadline: float) -> Plan:
    """The ``bundle`` search: :func:`~missionctl.allocation.search.improve`."""
    return improve(fleet, plan, iterations=iterations, deadline=deadline)[0]


def plan_queues(
    rf: RoundFleet,
    *,
    objective: str,
    budget_ms: float,
    slack: float = MAKESPAN_SLACK,
    iterations: int | None = None,
    improver: Improver = search_improver,
) -> QueuePlan:
    """The queue plan of one round (steps 1 to 3 of the module docstring).

    ``iterations`` overrides :func:`iterations_for`. ``budget_ms`` is CPU time of the calling
    thread (:func:`time.thread_time`); 0 means no budget. ``improver`` is the search (the
    ``routing`` policy passes OR-Tools).
    """
    t0 = time.thread_time()
    budget_s = math.inf if budget_ms <= 0 else budget_ms / 1000.0
    fleet = rf.fleet
    if not rf.tasks:
        return QueuePlan(rf.empty_plan(), fleet, False)
    held, new = rf.incumbent()
    had_queue = any(len(q) > (h is not None) for q, h in zip(held, rf.heads, strict=True))
    start, _ = regret_insert(fleet, held, new)
    movable = sum(len(q) - int(fleet.fixed[a]) for a, q in enumerate(start))
    changed = bool(new) or not had_queue
    if not changed and movable * fleet.n_agents > SEARCH_UNCHANGED_MAX:
        return QueuePlan(start, fleet, False)
    n_iter = iterations_for(movable, fleet.n_agents) if iterations is None else iterations
    n_iter = n_iter if changed else 0
    half = budget_s / 2 if objective == "distance" else budget_s
    best = improver(fleet, start, n_iter, t0 + half)
    judge = fleet
    if objective == "distance":
        # A round that changed the work sets the bound from its makespan plan. Otherwise the
        # incumbent's own makespan is the bound: the plan may fly less but not end later, and
        # a bound that moved from round to round (either way) would make the plan drift.
        cap = (1.0 + slack) * fleet.makespan(best) if changed else fleet.makespan(start)
        judge = fleet.with_objective(0.0, cap)
        best = improver(judge, best, n_iter, t0 + budget_s)
    old, got = judge.objective(start), judge.objective(best)
    least = judge.weight * REPLACE_MIN_S if judge.weight else REPLACE_MIN_COST
    better = got < old - max(REPLACE_THRESHOLD * abs(old), least) if had_queue else got < old
    return QueuePlan(best if better else start, judge, better)


@register_policy
class BundlePolicy(AllocationPolicy):
    """Per-agent task queues: regret insertion and local search, kept while they hold up."""

    name = "bundle"
    summary = "task queues planned like a vehicle router (insertion and local search)"
    plans_queues = True

    def allocate(self, problem: RoundProblem) -> Allocation:
        rf = round_fleet(problem)
        result = plan_queues(
            rf, objective=self.settings.objective, budget_ms=self.settings.plan_budget_ms
        )
        queues = rf.queues(result.plan)
        if self.settings.objective == "makespan":
            return Allocation(queues, "makespan", rf.fleet.makespan(result.plan))
        return Allocation(queues, "distance", rf.fleet.cost(result.plan))


@dataclass(frozen=True)
class Insertion:
    """Where one task goes: agent row, position in its queue, and the added length [m]."""

    agent: int
    position: int
    delta_m: float


def best_insertion(
    starts: np.ndarray,
    D: np.ndarray,
    queues: Sequence[Sequence[int]],
    task: int,
    scale: np.ndarray,
    *,
    fixed: Sequence[int] | None = None,
) -> Insertion | None:
    """The cheapest (agent, position) for one new task among existing queues (added distance).

    ``starts`` is (n_agents, n) lengths from each agent to every task, ``D`` (n, n) task-to-task,
    ``fixed[a]`` how many head tasks of agent ``a`` may not move (1 for a task in execution).
    Every place of every queue is priced in one numpy expression, for a coordinator that inserts
    a task without a round. Returns None if no agent can reach the task.
    """
    fleet = Fleet.make(starts, D, scale=scale, fixed=fixed, weight=0.0)
    layout = Layout.of(fleet, [list(q) for q in queues])
    price, where, added = insert_prices(layout, np.array([task]))
    a = int(np.argmin(price[:, 0]))
    if not math.isfinite(price[a, 0]):
        return None
    return Insertion(a, int(where[a, 0]), float(added[a, 0]))
