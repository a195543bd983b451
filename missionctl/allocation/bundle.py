"""Policy ``bundle``: ordered task queues built by sequential single-item insertion auctions.

Each round every agent's queue of not-yet-started tasks is rebuilt (so queues are re-optimized
whenever tasks arrive, finish or lose their agent, which all start a round). Starting from the
task each agent keeps in execution (fixed at the head), the announced tasks are auctioned one at a
time: every agent bids the marginal cost of inserting a task at the best place in its queue, and
the lowest bid over all (agent, task) pairs wins. Then the queues are improved: for the
``distance`` objective, a task moves to another place or agent while that lowers the total cost
(up to :data:`RELOCATE_MAX_TASKS` tasks); each queue is then reordered exactly by Held-Karp (up to
12 movable tasks) or by 2-opt and or-opt; and one agent's whole queue is handed to another while
that lowers the total (up to :data:`MERGE_MAX_TASKS` tasks), followed by the first two again.

Bids, by ``auction.objective``:

- ``distance``: the added route length times the agent's bid scale (``cost_scale``, divided by
  ``speed_mps`` for ``bid: time``), so the sum of route costs is minimized greedily;
- ``makespan``: the agent's new finish time (route length / speed + dwell times) times
  ``cost_scale``, so the latest finish is minimized greedily (the MiniMax rule).

The agent executes the head of its queue.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy
from missionctl.allocation.routes import improve_route, insertion_deltas, route_length

__all__ = [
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
) -> list[list[int]]:
    """Sequential insertion of ``candidates`` into per-agent queues.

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
        Needed for ``makespan``: agent speeds, cost scales and task dwell times.
    improve : bool
        Run 2-opt on each queue afterwards.

    Returns
    -------
    list of list of int
        Each agent's queue (head first). Candidates no agent may take are left out.
    """
    n_agents = starts.shape[0]
    queues: list[list[int]] = [[] if h is None else [h] for h in heads]
    fixed = np.array([0 if h is None else 1 for h in heads])
    length = np.array([route_length(starts[a], D, q) for a, q in enumerate(queues)])
    n_all = starts.shape[1]
    speed = np.ones(n_agents) if speed_mps is None else np.asarray(speed_mps, dtype=float)
    per_cost = np.ones(n_agents) if cost_scale is None else np.asarray(cost_scale, dtype=float)
    dwell = np.zeros(n_all) if dwell_s is None else np.asarray(dwell_s, dtype=float)
    busy = np.array([sum(dwell[t] for t in q) for q in queues], dtype=float)
    cand = np.asarray(candidates, dtype=int)
    left = np.ones(cand.size, dtype=bool)
    delta = np.full((n_agents, cand.size), np.inf)
    where = np.zeros((n_agents, cand.size), dtype=int)

    def reprice(a: int) -> None:
        d, p = insertion_deltas(starts[a], D, queues[a], cand, first=int(fixed[a]))
        delta[a] = np.where(allowed[a, cand] & left, d, np.inf)
        where[a] = p

    for a in range(n_agents):
        reprice(a)
    for _ in range(cand.size):
        if objective == "makespan":
            finish = (length[:, None] + delta) / speed[:, None] + busy[:, None] + dwell[cand]
            bids = finish * per_cost[:, None]
        else:
            bids = delta * scale[:, None]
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
    if improve:
        if objective == "distance" and cand.size <= RELOCATE_MAX_TASKS:
            _relocate(starts, D, queues, fixed, allowed, scale)
        queues = [_reorder(starts[a], D, q, int(fixed[a])) for a, q in enumerate(queues)]
        merge = objective == "distance" and cand.size <= MERGE_MAX_TASKS
        if merge and _merge(starts, D, queues, fixed, allowed, scale):
            _relocate(starts, D, queues, fixed, allowed, scale)
            queues = [_reorder(starts[a], D, q, int(fixed[a])) for a, q in enumerate(queues)]
    return queues


def _cost(starts: np.ndarray, D: np.ndarray, queue: list[int], scale: float) -> float:
    return route_length(starts, D, queue) * scale


def _merge(
    starts: np.ndarray,
    D: np.ndarray,
    queues: list[list[int]],
    fixed: np.ndarray,
    allowed: np.ndarray,
    scale: np.ndarray,
) -> bool:
    """Hand one agent's whole movable queue to another while that lowers the total (in place).

    Single-task moves cannot empty a queue whose tasks only pay off together (one agent
    chaining a cluster another agent also reaches); this move can. Returns whether any merge
    was made.
    """
    merged = False
    while True:
        best: tuple[float, int, int, list[int]] | None = None
        for b, qb in enumerate(queues):
            tail = qb[int(fixed[b]) :]
            if not tail:
                continue
            before_b = _cost(starts[b], D, qb, scale[b])
            after_b = _cost(starts[b], D, qb[: int(fixed[b])], scale[b])
            for a, qa in enumerate(queues):
                if a == b or not allowed[a, tail].all():
                    continue
                joined = _reorder(starts[a], D, qa + tail, int(fixed[a]))
                gain = (
                    before_b
                    - after_b
                    + _cost(starts[a], D, qa, scale[a])
                    - _cost(starts[a], D, joined, scale[a])
                )
                if gain > 1e-9 and (best is None or gain > best[0]):
                    best = (gain, a, b, joined)
        if best is None:
            return merged
        _, a, b, joined = best
        queues[a] = joined
        queues[b] = queues[b][: int(fixed[b])]
        merged = True


def _relocate(
    starts: np.ndarray,
    D: np.ndarray,
    queues: list[list[int]],
    fixed: np.ndarray,
    allowed: np.ndarray,
    scale: np.ndarray,
    *,
    max_passes: int = 20,
) -> None:
    """Move single tasks between places and agents while the total bid cost drops (in place)."""
    for _ in range(max_passes):
        moved = False
        for a in range(len(queues)):
            pos = int(fixed[a])
            while pos < len(queues[a]):
                task = queues[a][pos]
                rest = queues[a][:pos] + queues[a][pos + 1 :]
                saving = (
                    route_length(starts[a], D, queues[a]) - route_length(starts[a], D, rest)
                ) * scale[a]
                best: tuple[float, int, int] | None = None
                for b in np.flatnonzero(allowed[:, task]):
                    qb = rest if b == a else queues[b]
                    d, p = insertion_deltas(starts[b], D, qb, np.array([task]), first=int(fixed[b]))
                    cost = float(d[0] * scale[b])
                    if cost < saving - 1e-9 and (best is None or cost < best[0]):
                        best = (cost, int(b), int(p[0]))
                if best is None:
                    pos += 1
                    continue
                _, to, at = best
                queues[a] = rest
                queues[to].insert(at, task)
                moved = True
                if to != a:
                    continue  # the next task slid into ``pos``
                pos += 1
        if not moved:
            return


def _reorder(start: np.ndarray, D: np.ndarray, queue: list[int], fixed: int) -> list[int]:
    """The queue's movable tail in the best order found (exact up to 12 tasks)."""
    from missionctl.allocation.baselines import EXACT_TOUR_MAX, held_karp_path

    tail = queue[fixed:]
    if len(tail) < 2:
        return queue
    if len(tail) > EXACT_TOUR_MAX:
        return improve_route(start, D, queue, first=fixed)
    head = queue[:fixed]
    row = D[head[-1]] if head else start
    order, _ = held_karp_path(row[tail], D[np.ix_(tail, tail)])
    better = head + [tail[i] for i in order]
    if route_length(start, D, better) < route_length(start, D, queue) - 1e-9:
        return better
    return queue


@register_policy
class BundlePolicy(AllocationPolicy):
    """Per-agent task queues by sequential insertion; objective distance or makespan."""

    name = "bundle"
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
