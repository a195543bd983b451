"""One auction round: announce, bid, award. The round semantics are defined here, once.

1. **Announce.** Of the open ``tasks`` the coordinator passes, every task is announced except one
   an agent of ``agents`` is executing (``AgentState.executing``): that task stays with its agent.
   With ``preempt=True`` tasks in execution are announced too. So unassigned tasks and assigned
   tasks whose execution has not begun are re-auctioned every round, and a better placed agent can
   take them over. An ``executing`` id that is not among ``tasks`` (finished, cancelled) is
   ignored.
2. **Bid.** ``agents`` are the bidders: the coordinator passes only agents that are alive and in
   contact. A task's ``requires`` capability filters who may bid; the policy may narrow the pairs
   further (local bidding). A bid is the path length [m] from the agent's position (cost oracle,
   one cached cost-to-go field per task) times ``cost_scale``; with ``bid: time`` it is divided by
   ``speed_mps`` too. An unreachable pair has no bid (``inf``). Under one-step policies an agent
   that keeps a task in execution does not bid.
3. **Award.** The policy turns bids into each agent's ordered queue. ``RoundResult.awards`` gives
   every bidder its new queue, with its kept task first. An award that changes an agent's queue
   head before execution began just retargets the agent (nothing was started). With
   ``preempt=True``, an agent whose task in execution is not the head of its new queue must halt
   it (``RoundResult.preempted``); the task then belongs to whoever was awarded it, or goes back
   to the pool if nobody was.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from missionctl.allocation.oracle import CostOracle, length_matrix
from missionctl.allocation.policy import AllocationPolicy, RoundProblem
from missionctl.allocation.state import AgentState, TaskState, capable
from missionctl.errors import AllocationError

__all__ = ["RoundResult", "bid_scale", "round_problem", "run_round"]


@dataclass(frozen=True)
class RoundResult:
    """What a round decided.

    Attributes
    ----------
    awards : dict of agent name to tuple of task ids
        Every bidder's new ordered queue (kept task first; one-step policies give at most one).
    announced : tuple of str
        The task ids auctioned, the columns of ``bids``.
    agents : tuple of str
        The bidders, the rows of ``bids``.
    bids : array (n_agents, n_announced)
        Bids in bid units; ``inf`` where there was none.
    lengths_m : array (n_agents, n_announced)
        The path lengths behind the bids [m]; ``inf`` where not asked or unreachable.
    scale : array (n_agents,)
        Bid units per metre of each agent (see :func:`bid_scale`).
    kept : dict of agent name to task id
        Tasks in execution that stayed with their agent unannounced.
    preempted : dict of agent name to task id
        With ``preempt``: tasks in execution their agent must halt.
    unassigned : tuple of str
        Announced tasks that nobody was awarded.
    objective : str
        What the policy optimized; ``value`` is its value.
    value : float
    """

    awards: dict[str, tuple[str, ...]]
    announced: tuple[str, ...]
    agents: tuple[str, ...]
    bids: np.ndarray
    lengths_m: np.ndarray
    scale: np.ndarray
    kept: dict[str, str]
    preempted: dict[str, str]
    unassigned: tuple[str, ...]
    objective: str
    value: float

    def bid(self, agent: str, task: str) -> float:
        """The bid of ``agent`` on announced ``task`` (``inf`` if none)."""
        return float(self.bids[self.agents.index(agent), self.announced.index(task)])


def bid_scale(agents: Sequence[AgentState], bid: str) -> np.ndarray:
    """Bid units per metre for each agent: ``cost_scale`` or ``cost_scale / speed_mps``."""
    scale = np.array([a.cost_scale for a in agents], dtype=float)
    if bid == "time":
        scale = scale / np.array([a.speed_mps for a in agents], dtype=float)
    return scale


def _unique(names: Sequence[str], what: str) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise AllocationError(f"{what} {name!r} appears twice in one round")
        seen.add(name)


def round_problem(
    agents: Sequence[AgentState],
    tasks: Sequence[TaskState],
    policy: AllocationPolicy,
    oracle: CostOracle,
    *,
    preempt: bool = False,
) -> RoundProblem:
    """Steps 1 and 2 of a round (announce, bid): what ``policy`` is asked to allocate.

    Raises
    ------
    AllocationError
        Duplicate agent names or task ids, or two agents executing one task.
    """
    agents = tuple(agents)
    tasks = tuple(tasks)
    _unique([a.name for a in agents], "agent")
    _unique([t.id for t in tasks], "task")
    by_id = {t.id: t for t in tasks}
    kept: dict[str, TaskState] = {}
    holder: dict[str, str] = {}
    for a in agents:
        if a.executing is None or a.executing not in by_id:
            continue
        if a.executing in holder:
            raise AllocationError(
                f"task {a.executing!r} is executed by both {holder[a.executing]!r} and {a.name!r}"
            )
        holder[a.executing] = a.name
        if not preempt:
            kept[a.name] = by_id[a.executing]
    kept_ids = {t.id for t in kept.values()}
    announced = tuple(t for t in tasks if t.id not in kept_ids)

    mask = capable(agents, announced)
    narrowed = policy.bid_mask(agents, announced)
    if narrowed is not None:
        mask &= narrowed
    if not policy.plans_queues:
        for i, a in enumerate(agents):
            if a.name in kept:
                mask[i, :] = False
    lengths = policy.filter_bids(length_matrix(oracle, agents, announced, mask))
    scale = bid_scale(agents, policy.settings.bid)
    bids = lengths * scale[:, None]
    return RoundProblem(agents, announced, lengths, bids, scale, kept, oracle, policy.settings)


def run_round(
    agents: Sequence[AgentState],
    tasks: Sequence[TaskState],
    policy: AllocationPolicy,
    oracle: CostOracle,
    *,
    preempt: bool = False,
) -> RoundResult:
    """Run one auction round with the semantics of this module's docstring.

    Raises
    ------
    AllocationError
        Duplicate agent names or task ids, two agents executing one task, or a policy that
        awards a task twice.
    """
    problem = round_problem(agents, tasks, policy, oracle, preempt=preempt)
    agents, announced, kept = problem.agents, problem.tasks, problem.kept
    by_id = {t.id: t for t in tasks}
    allocation = policy.allocate(problem)

    awards: dict[str, tuple[str, ...]] = {}
    owner: dict[str, str] = {}
    for a in agents:
        head = (kept[a.name].id,) if a.name in kept else ()
        queue = head + tuple(allocation.queues.get(a.name, ()))
        for tid in queue:
            if tid in owner:
                raise AllocationError(
                    f"policy {policy.name!r} awarded task {tid!r} to both {owner[tid]!r} "
                    f"and {a.name!r}"
                )
            owner[tid] = a.name
        awards[a.name] = queue
    preempted = {
        a.name: a.executing
        for a in agents
        if preempt
        and a.executing is not None
        and a.executing in by_id
        and awards[a.name][:1] != (a.executing,)
    }
    return RoundResult(
        awards=awards,
        announced=tuple(t.id for t in announced),
        agents=tuple(a.name for a in agents),
        bids=problem.bids,
        lengths_m=problem.lengths_m,
        scale=problem.scale,
        kept={name: t.id for name, t in kept.items()},
        preempted=preempted,
        unassigned=tuple(t.id for t in announced if t.id not in owner),
        objective=allocation.objective,
        value=allocation.value,
    )
