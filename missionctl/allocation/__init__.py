"""Allocation: bids to awards.

The reference system's linear assignment and profit transform (policy ``reactive``), ordered
task queues by sequential insertion (``bundle``), local bidding (``local``), the baselines
``tour`` and ``greedy``, one documented round (:func:`run_round`), a planning playout and the
``missionctl plan`` entry point. See docs/allocation.md.
"""

# The built-in policies register themselves with the registry when imported; importing them here,
# with the package, makes the registry complete before anyone can ask it for a name.
from missionctl.allocation import baselines, bundle, local, reactive, routing  # noqa: F401
from missionctl.allocation.assignment import (
    Assignment,
    profit_matrix,
    solve_assignment,
    solve_profit,
)
from missionctl.allocation.oracle import (
    CostOracle,
    EuclideanCostOracle,
    MatrixCostOracle,
    PlannerCostOracle,
    length_matrix,
    task_length_matrix,
)
from missionctl.allocation.plan import Award, PlanResult, plan_mission
from missionctl.allocation.playout import PlayoutResult, playout
from missionctl.allocation.policy import (
    Allocation,
    AllocationPolicy,
    RoundProblem,
    make_policy,
    policy_names,
    policy_schema,
    policy_summaries,
    register_policy,
    registered_policies,
    unregister_policy,
)
from missionctl.allocation.round import RoundResult, bid_scale, run_round
from missionctl.allocation.state import AgentState, TaskState, agent_state, capable, task_state

__all__ = [
    "AgentState",
    "Allocation",
    "AllocationPolicy",
    "Assignment",
    "Award",
    "CostOracle",
    "EuclideanCostOracle",
    "MatrixCostOracle",
    "PlanResult",
    "PlannerCostOracle",
    "PlayoutResult",
    "RoundProblem",
    "RoundResult",
    "TaskState",
    "agent_state",
    "bid_scale",
    "capable",
    "length_matrix",
    "make_policy",
    "plan_mission",
    "playout",
    "policy_names",
    "policy_schema",
    "policy_summaries",
    "profit_matrix",
    "register_policy",
    "registered_policies",
    "run_round",
    "solve_assignment",
    "solve_profit",
    "task_length_matrix",
    "task_state",
    "unregister_policy",
]
