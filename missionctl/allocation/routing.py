"""Policy ``routing``: the queue plan polished by OR-Tools' vehicle-routing solver.

A round runs as in ``bundle`` (:func:`~missionctl.allocation.bundle.plan_queues`: the incumbent
queues with the new tasks inserted, replaced only by a plan better by the threshold), but each
plan is then handed to OR-Tools' guided local search on the same model
(:mod:`missionctl.allocation.ortools_model`) as its initial solution, for
``auction.plan_budget_ms`` of wall-clock time, and OR-Tools' plan is kept where it is better
under the exact objective.

So ``routing`` is never worse than ``bundle`` in a round, and shows what a general solver adds
to it within a budget. It is not deterministic: OR-Tools' search ends at its time limit, which
depends on the machine. The independent reference, OR-Tools from its own first solution for
60 s, is in ``benchmarks/allocation_quality.py``.
"""

from __future__ import annotations

from missionctl.allocation.bundle import plan_queues, search_improver
from missionctl.allocation.fleet import Fleet, Plan
from missionctl.allocation.ortools_model import solve_routing
from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy
from missionctl.allocation.problem import round_fleet

__all__ = ["RoutingPolicy"]


@register_policy
class RoutingPolicy(AllocationPolicy):
    """Queue plans by ``bundle``'s search, then OR-Tools' guided local search from them."""

    name = "routing"
    summary = "the bundle plan polished by OR-Tools' vehicle-routing solver, within the budget"
    plans_queues = True
    deterministic = False

    def allocate(self, problem: RoundProblem) -> Allocation:
        rf = round_fleet(problem)
        tasks = list(range(len(rf.tasks)))
        budget_s = self.settings.plan_budget_ms / 1000.0
        share = budget_s / 2 if self.settings.objective == "distance" else budget_s

        def polish(fleet: Fleet, plan: Plan, iterations: int, deadline: float) -> Plan:
            del deadline  # the search is cheap; OR-Tools gets the wall-clock budget
            seed = search_improver(fleet, plan, iterations, float("inf"))
            got = solve_routing(
                fleet, tasks, initial=seed, time_limit_s=share, heads=list(rf.heads)
            )
            if got.solved and fleet.objective(got.plan) < fleet.objective(seed):
                return got.plan
            return seed

        result = plan_queues(rf, objective=self.settings.objective, budget_ms=0.0, improver=polish)
        queues = rf.queues(result.plan)
        if self.settings.objective == "makespan":
            return Allocation(queues, "makespan", rf.fleet.makespan(result.plan))
        return Allocation(queues, "distance", rf.fleet.cost(result.plan))
