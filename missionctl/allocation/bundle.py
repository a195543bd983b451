"""Policy ``bundle``: ordered task queues built by sequential single-item insertion auctions.

Each round every agent's queue of not-yet-started tasks is rebuilt (so queues are re-optimized
whenever tasks arrive, finish or lose their agent, which all start a round). Starting from the
task each agent keeps in execution (fixed at the head), the announced tasks are auctioned one at a
time: every agent bids the marginal cost of inserting a task at the best place in its queue, and
the lowest bid over all (agent, task) pairs wins. Then the queues are improved by the moves of
:mod:`missionctl.allocation.moves`: for the ``distance`` objective, a task moves to another place
or agent while that lowers the total cost (up to :data:`RELOCATE_MAX_TASKS` tasks); each queue is
then reordered exactly by Held-Karp (up to 12 movable tasks) or by 2-opt and or-opt; and one
agent's whole queue is handed to another while that lowers the total (up to
:data:`MERGE_MAX_TASKS` tasks), followed by the first two again.

Objectives, by ``auction.objective`` (an agent's finish is its route length / speed plus the
dwell times of its queue; the makespan is the latest finish):

- ``makespan``: the bid is the agent's new finish times ``cost_scale`` (the MiniMax rule); after
  reordering, tasks move off the latest agent while that ends the mission earlier
  (:func:`~missionctl.allocation.moves.balance_makespan`);
- ``distance``: the total route cost (length times ``cost_scale``, divided by ``speed_mps`` for
  ``bid: time``) is minimized among plans whose makespan stays within :data:`MAKESPAN_SLACK` of
  the MiniMax plan's, built first in the same round. Bids are the added cost, slots that would
  finish beyond the bound are not offered, and relocation and merging keep every receiver
  within it. Distance alone chains tasks onto one agent and makes missions long; see
  docs/allocation.md.

The agent executes the head of its queue.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from missionctl.allocation.moves import (
    balance_makespan,
    finish_s,
    merge_queues,
    relocate_tasks,
    reorder_queue,
)
from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy
from missionctl.allocation.routes import insertion_deltas, route_length

__all__ = [
    "MAKESPAN_SLACK",
    "MERGE_MAX_TASKS",
    "RELOCATE_MAX_TASKS",
    "BundlePolicy",
    "Insertion",
    "best_insertion",
    "build_queues",
]

#: Above this many tasks in a round, the relocation pass is skipped (it is O(tasks * agents)
#: insertions per pass); sequential insertion and per-queue reordering still run.
RELOCATE_MAX_TASKS = 200
#: Above this many tasks in a round, the queue-merging pass is skipped (agents^2 reorders).
MERGE_MAX_TASKS = 60
#: ``objective: distance`` minimizes total distance among plans whose makespan is at most this
#: fraction above the MiniMax (``makespan``) plan's, built in the same round.
MAKESPAN_SLACK = 0.05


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
    """The cheapest (agent, position) for one new task among existing queues (distance objective).

    ``starts`` is (n_agents, n) lengths from each agent to every task, ``D`` (n, n) task-to-task,
    ``fixed[a]`` how many head tasks of agent ``a`` may not move (1 for a task in execution).
    Every insertion slot of every queue is priced at once: the queues are laid end to end in one
    array, so the cost is a handful of numpy operations whatever the fleet size. Returns None if
    no agent can reach the task.
    """
    n_agents = len(queues)
    lens = np.array([len(q) for q in queues], dtype=np.int64)
    flat = np.fromiter((t for q in queues for t in q), dtype=np.int64, count=int(lens.sum()))
    first_task = np.concatenate([[0], np.cumsum(lens)[:-1]])
    owner = np.repeat(np.arange(n_agents), lens + 1)
    pos = np.arange(owner.size) - np.repeat(first_task + np.arange(n_agents), lens + 1)
    at_start = pos == 0
    at_end = pos == lens[owner]
    k = first_task[owner] + pos  # the task now at this slot (if not at the end)
    prev_task = flat[np.clip(k - 1, 0, max(flat.size - 1, 0))] if flat.size else k
    next_task = flat[np.clip(k, 0, max(flat.size - 1, 0))] if flat.size else k
    into = np.where(at_start, starts[owner, task], D[prev_task, task] if flat.size else 0.0)
    out = np.where(at_end, 0.0, D[task, next_task] if flat.size else 0.0)
    gone_start = starts[owner, next_task] if flat.size else np.zeros(owner.size)
    gone_mid = D[prev_task, next_task] if flat.size else np.zeros(owner.size)
    gone = np.where(at_end, 0.0, np.where(at_start, gone_start, gone_mid))
    with np.errstate(invalid="ignore"):
        delta = into + out - gone
    delta = np.where(np.isnan(delta), np.inf, delta)
    if fixed is not None:
        delta[pos < np.asarray(fixed, dtype=np.int64)[owner]] = np.inf
    bids = delta * np.asarray(scale, dtype=float)[owner]
    best = int(np.argmin(bids))
    if not np.isfinite(bids[best]):
        return None
    return Insertion(int(owner[best]), int(pos[best]), float(delta[best]))


def build_queues(
    starts: np.ndarray,
    D: np.ndarray,
    heads: Sequence[int | None],
    candidates: Sequence[int],
    allowed: np.ndarray,
    *,
    scale: np.ndarray,
    objective: str = "distance",
    speed_mps: np.ndarray | None = None,
    cost_scale: np.ndarray | None = None,
    dwell_s: np.ndarray | None = None,
    improve: bool = True,
    makespan_slack: float | None = MAKESPAN_SLACK,
) -> list[list[int]]:
    """Per-agent queues for ``candidates``: sequential insertion, then local search.

    Parameters
    ----------
    starts : array (n_agents, n)
        Lengths from each agent to every task [m].
    D : array (n, n)
        Task-to-task lengths [m].
    heads : sequence of int or None
        Each agent's task in execution (kept at the head), or None.
    candidates : sequence of int
        The tasks to allocate.
    allowed : array of bool (n_agents, n)
        Who may take which task (capability, reachability, mask).
    scale : array (n_agents,)
        Bid units per metre, for ``objective="distance"``.
    objective : {"distance", "makespan"}
    speed_mps, cost_scale, dwell_s : arrays
        Agent speeds, cost scales and task dwell times (finish times; default 1, 1 and 0).
    improve : bool
        Run the local-search moves afterwards.
    makespan_slack : float or None
        ``distance`` only: the plan's makespan may exceed the MiniMax plan's by at most this
        fraction (:data:`MAKESPAN_SLACK`). None minimizes distance alone.

    Returns
    -------
    list of list of int
        Each agent's queue (head first). Candidates no agent may take are left out.
    """
    n_agents, n_all = starts.shape
    fleet = _Fleet(
        starts=starts,
        D=D,
        heads=list(heads),
        cand=np.asarray(candidates, dtype=int),
        allowed=allowed,
        scale=np.asarray(scale, dtype=float),
        speed=np.ones(n_agents) if speed_mps is None else np.asarray(speed_mps, dtype=float),
        per_cost=np.ones(n_agents) if cost_scale is None else np.asarray(cost_scale, dtype=float),
        dwell=np.zeros(n_all) if dwell_s is None else np.asarray(dwell_s, dtype=float),
    )
    if objective == "makespan" or makespan_slack is None:
        return fleet.plan(objective, math.inf, improve)
    # Above RELOCATE_MAX_TASKS the bound comes from MiniMax insertion alone: reordering both
    # plans of a 500-task round would double its cost for a bound that is only looser.
    small = len(fleet.cand) <= RELOCATE_MAX_TASKS
    minimax = fleet.plan("makespan", math.inf, improve and small)
    bound = [list(q) for q in minimax]
    if improve and small:
        # A tighter bound; only its makespan is used, so its re-dealing costs no churn.
        fixed = np.array([0 if h is None else 1 for h in fleet.heads])
        balance_makespan(starts, D, bound, fixed, allowed, speed=fleet.speed, dwell=fleet.dwell)
    cap = (1.0 + makespan_slack) * fleet.makespan(bound)
    plan = fleet.plan("distance", cap, improve)
    # The bound plan is within the bound by construction; the capped search is greedy, so the
    # shortest of the three that covers every task and keeps the bound wins.
    n_covered = sum(map(len, bound))
    fits = [
        q
        for q in (plan, minimax, bound)
        if sum(map(len, q)) >= n_covered and fleet.makespan(q) <= cap + 1e-9
    ]
    return min(fits, key=fleet.total)


@dataclass(frozen=True)
class _Fleet:
    """One build's inputs; :meth:`plan` runs insertion and the moves for one objective."""

    starts: np.ndarray
    D: np.ndarray
    heads: list[int | None]
    cand: np.ndarray
    allowed: np.ndarray
    scale: np.ndarray
    speed: np.ndarray
    per_cost: np.ndarray
    dwell: np.ndarray

    def finish(self, queues: list[list[int]]) -> np.ndarray:
        return np.array(
            [
                finish_s(self.starts[a], self.D, q, self.speed[a], self.dwell)
                for a, q in enumerate(queues)
            ]
        )

    def makespan(self, queues: list[list[int]]) -> float:
        return float(self.finish(queues).max(initial=0.0))

    def total(self, queues: list[list[int]]) -> float:
        return sum(
            route_length(self.starts[a], self.D, q) * self.scale[a] for a, q in enumerate(queues)
        )

    def plan(self, objective: str, cap_s: float, improve: bool) -> list[list[int]]:
        """Insertion and local search for one objective, every receiver finishing by ``cap_s``.

        The ``makespan`` objective's queues are not balanced (:func:`balance_makespan`):
        balancing re-deals tasks between near-equal agents from round to round, and in the
        reference dry runs that churn made missions longer (cave (i): 150 s without, 210 s
        with). Only the ``distance`` objective's bound uses it.
        """
        starts, D, cand, dwell = self.starts, self.D, self.cand, self.dwell
        n_agents = starts.shape[0]
        queues: list[list[int]] = [[] if h is None else [h] for h in self.heads]
        fixed = np.array([0 if h is None else 1 for h in self.heads])
        length = np.array([route_length(starts[a], D, q) for a, q in enumerate(queues)])
        busy = np.array([sum(dwell[t] for t in q) for q in queues], dtype=float)
        left = np.ones(cand.size, dtype=bool)
        delta = np.full((n_agents, cand.size), np.inf)
        where = np.zeros((n_agents, cand.size), dtype=int)

        def reprice(a: int) -> None:
            d, p = insertion_deltas(starts[a], D, queues[a], cand, first=int(fixed[a]))
            delta[a] = np.where(self.allowed[a, cand] & left, d, np.inf)
            where[a] = p

        for a in range(n_agents):
            reprice(a)
        for _ in range(cand.size):
            finish = (length[:, None] + delta) / self.speed[:, None] + busy[:, None] + dwell[cand]
            if objective == "makespan":
                bids = finish * self.per_cost[:, None]
            else:
                bids = np.where(finish <= cap_s + 1e-9, delta * self.scale[:, None], np.inf)
                if not np.isfinite(bids).any():
                    # Nothing fits under the bound: place the task where it finishes earliest.
                    bids = finish * self.per_cost[:, None]
            flat = int(np.argmin(bids))
            a, c = divmod(flat, cand.size)
            if not np.isfinite(bids[a, c]):
                break
            queues[a].insert(int(where[a, c]), int(cand[c]))
            length[a] += delta[a, c]
            busy[a] += dwell[cand[c]]
            left[c] = False
            delta[:, c] = np.inf
            reprice(a)
        if not improve:
            return queues
        sp = self.speed
        if objective == "makespan":
            return [reorder_queue(starts[a], D, q, int(fixed[a])) for a, q in enumerate(queues)]
        args = (starts, D, queues, fixed, self.allowed, self.scale)
        if cand.size <= RELOCATE_MAX_TASKS:
            relocate_tasks(*args, speed=sp, dwell=dwell, cap_s=cap_s)
        queues[:] = [reorder_queue(starts[a], D, q, int(fixed[a])) for a, q in enumerate(queues)]
        if cand.size <= MERGE_MAX_TASKS and merge_queues(*args, speed=sp, dwell=dwell, cap_s=cap_s):
            relocate_tasks(*args, speed=sp, dwell=dwell, cap_s=cap_s)
            queues[:] = [
                reorder_queue(starts[a], D, q, int(fixed[a])) for a, q in enumerate(queues)
            ]
        return queues


@register_policy
class BundlePolicy(AllocationPolicy):
    """Per-agent task queues by sequential insertion; objective distance or makespan."""

    name = "bundle"
    summary = "task queues by sequential insertion"
    plans_queues = True

    def allocate(self, problem: RoundProblem) -> Allocation:
        every, D = problem.task_lengths()
        index = {t.id: k for k, t in enumerate(every)}
        n_ann = len(problem.tasks)
        starts = np.full((len(problem.agents), len(every)), np.inf)
        starts[:, :n_ann] = problem.lengths_m
        heads: list[int | None] = []
        for a, agent in enumerate(problem.agents):
            kept = problem.kept.get(agent.name)
            if kept is None:
                heads.append(None)
                continue
            heads.append(index[kept.id])
            starts[a, index[kept.id]] = problem.oracle.agent_to_task(agent, kept)
        allowed = np.zeros_like(starts, dtype=bool)
        allowed[:, :n_ann] = np.isfinite(problem.lengths_m)
        speed = np.array([a.speed_mps for a in problem.agents], dtype=float)
        cost_scale = np.array([a.cost_scale for a in problem.agents], dtype=float)
        dwell = np.array([t.dwell_s for t in every], dtype=float)
        queues = build_queues(
            starts,
            D,
            heads,
            range(n_ann),
            allowed,
            scale=problem.scale,
            objective=self.settings.objective,
            speed_mps=speed,
            cost_scale=cost_scale,
            dwell_s=dwell,
        )
        out: dict[str, tuple[str, ...]] = {}
        total = 0.0
        finish = 0.0
        for a, (agent, q) in enumerate(zip(problem.agents, queues, strict=True)):
            out[agent.name] = tuple(every[k].id for k in q if k < n_ann)
            length = route_length(starts[a], D, q)
            total += length * problem.scale[a]
            finish = max(finish, length / speed[a] + sum(dwell[k] for k in q))
        if self.settings.objective == "makespan":
            return Allocation(out, "makespan", finish)
        return Allocation(out, "distance", total)
