"""Makespan-aware construction of queues: regret insertion under the plan objective.

Every unplanned task is priced at the best place of every agent's queue (numpy over all places
and tasks at once); the price is the change of the plan objective of
:mod:`missionctl.allocation.fleet`, so an insertion that makes the mission end later costs the
objective's ``weight`` per second on top of the added distance. The task whose *regret* is
largest (how much more its second-best and third-best agents would cost than its best) is
inserted first, where it costs least: tasks with one good option are placed before others take
it. After an insertion only the receiving agent's places are priced again, so a round of ``n``
tasks costs ``n`` small updates, not ``n`` full pricings.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from missionctl.allocation.fleet import PENALTY, Fleet, Layout, Plan

__all__ = ["REGRET_K", "insert_prices", "regret_insert"]

#: Regret over the best and the next ``REGRET_K - 1`` agents (regret-3).
REGRET_K = 3


def _agent_row(
    fleet: Fleet, a: int, queue: Sequence[int], tasks: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The least added length of each task in agent ``a``'s queue, and the position."""
    q = np.asarray(queue, dtype=np.int64)
    pos = np.arange(int(fleet.fixed[a]), q.size + 1)
    prev = np.where(pos > 0, q[np.maximum(pos - 1, 0)] if q.size else -1, -1)
    nxt = np.where(pos < q.size, q[np.minimum(pos, max(q.size - 1, 0))] if q.size else -1, -1)
    agent = np.full(pos.size, a)
    gap = fleet.bridge(agent, prev, nxt)
    added = (
        fleet.leg_in(agent[:, None], prev[:, None], tasks[None, :])
        + fleet.leg_out(agent[:, None], tasks[None, :], nxt[:, None])
        - gap[:, None]
    )
    added = np.where(np.isfinite(added), added, np.inf)
    best = np.argmin(added, axis=0)
    got = added[best, np.arange(tasks.size)]
    got = np.where(fleet.allowed[a, tasks], got, np.inf)
    return got, pos[best]


def _prices(
    fleet: Fleet, added: np.ndarray, tasks: np.ndarray, length: np.ndarray, busy: np.ndarray
) -> np.ndarray:
    """Objective change of each (agent, task) insertion of ``added`` length."""
    finish = fleet.ready + length / fleet.speed + busy
    top = np.argsort(-finish, kind="stable")[:2]
    first = finish[top[0]] if top.size else 0.0
    second = finish[top[1]] if top.size > 1 else 0.0
    others = np.where(np.arange(fleet.n_agents) == (top[0] if top.size else -1), second, first)
    new = finish[:, None] + added / fleet.speed[:, None] + fleet.dwell[tasks][None, :]
    price = added * fleet.scale[:, None]
    if fleet.weight:
        price = price + fleet.weight * (np.maximum(others[:, None], new) - first)
    if math.isfinite(fleet.cap_s):
        cap = fleet.cap_s
        over = np.maximum(new - cap, 0.0) - np.maximum(finish - cap, 0.0)[:, None]
        price = price + PENALTY * over
    return np.where(np.isfinite(added), price, np.inf)


def insert_prices(layout: Layout, tasks: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The best place of each task in each agent's queue, and what it costs.

    Every place of every queue is priced in one numpy expression over the layout's gaps.

    Returns
    -------
    price : array (n_agents, len(tasks))
        Objective change of inserting the task at that agent's best place (``inf``: not allowed).
    position : array of int (n_agents, len(tasks))
        The index in the agent's queue of that place.
    added_m : array (n_agents, len(tasks))
        The length it adds to that agent's route [m].
    """
    fleet = layout.fleet
    t = np.asarray(tasks, dtype=np.int64)
    own = layout.gap_owner
    added = (
        fleet.leg_in(own[:, None], layout.gap_prev[:, None], t[None, :])
        + fleet.leg_out(own[:, None], t[None, :], layout.gap_next[:, None])
        - layout.gap_cost[:, None]
    )
    added = np.where(np.isfinite(added), added, np.inf)
    # Gaps are grouped by agent, in agent order, and every agent has at least one.
    first = np.searchsorted(own, np.arange(fleet.n_agents))
    best = np.minimum.reduceat(added, first, axis=0)
    # The first gap of each agent that holds its minimum.
    at_min = np.where(added <= best[own], np.arange(own.size)[:, None], own.size)
    gap = np.minimum(np.minimum.reduceat(at_min, first, axis=0), own.size - 1)
    best = np.where(fleet.allowed[:, t], best, np.inf)
    return _prices(fleet, best, t, layout.length, layout.busy), layout.gap_pos[gap], best


def regret_insert(
    fleet: Fleet,
    plan: Plan,
    tasks: Sequence[int],
    *,
    noise: np.ndarray | None = None,
    in_order: bool = False,
) -> tuple[Plan, list[int]]:
    """Insert ``tasks`` into ``plan`` by regret-``REGRET_K`` insertion.

    ``noise`` (one factor per task, around 1) perturbs the regrets for a randomized rebuild.
    With ``in_order`` the tasks are inserted in the order given instead, each at its cheapest
    place (a randomized rebuild passes a shuffled order). Returns the new plan and the tasks no
    agent may take.
    """
    plan = [list(q) for q in plan]
    left = np.asarray(list(tasks), dtype=np.int64)
    if left.size == 0:
        return plan, []
    layout = Layout.of(fleet, plan)
    length, busy = layout.length.copy(), layout.busy.copy()
    added = np.empty((fleet.n_agents, left.size))
    where = np.empty((fleet.n_agents, left.size), dtype=np.int64)
    for a, q in enumerate(plan):
        added[a], where[a] = _agent_row(fleet, a, q, left)
    none = ~np.isfinite(added).any(axis=0)
    skipped = [int(x) for x in left[none]]
    keep = ~none
    left, added, where = left[keep], added[:, keep], where[:, keep]
    factors = None if noise is None else np.asarray(noise, dtype=float)[keep]
    while left.size:
        price = _prices(fleet, added, left, length, busy)
        if in_order:
            c = 0
        else:
            order = np.sort(price, axis=0)
            k = min(REGRET_K, order.shape[0])
            # A task with a single option gets a huge regret: it goes first.
            rest = np.where(np.isfinite(order[1:k]), order[1:k], 1e30)
            regret = (rest - order[0]).sum(axis=0) if k > 1 else np.zeros(left.size)
            if factors is not None:
                regret = regret * factors
            # Largest regret first; ties: the cheaper insertion, then the lower task index.
            c = int(np.lexsort((left, order[0], -regret))[0])
        a = int(np.argmin(price[:, c]))
        task = int(left[c])
        if math.isfinite(price[a, c]):
            plan[a].insert(int(where[a, c]), task)
            length[a] += added[a, c]
            busy[a] += fleet.dwell[task]
        else:
            skipped.append(task)  # every place became unreachable (asymmetric lengths)
        left = np.delete(left, c)
        added = np.delete(added, c, axis=1)
        where = np.delete(where, c, axis=1)
        if factors is not None:
            factors = np.delete(factors, c)
        if left.size:
            added[a], where[a] = _agent_row(fleet, a, plan[a], left)
    return plan, skipped
