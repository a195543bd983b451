"""Local search on a fleet's queues under the plan objective, and an iterated search around it.

Moves, each family priced for every candidate of every queue in one numpy evaluation on a
:class:`~missionctl.allocation.fleet.Layout`:

- **relocate / or-opt**: a segment of 1 to :data:`MAX_SEGMENT` consecutive tasks, either way
  round, moves to any place of any queue (its own included);
- **swap**: two tasks of different queues trade queues, each going to its best place in the
  other (SWAP*);
- **2-opt\\***: two queues exchange their tails;
- **2-opt**: a stretch of one queue is reversed.

:func:`descend` takes the best improving move until none improves the objective. :func:`improve`
iterates around it: it removes a few tasks (one and its nearest movable neighbours, some of the
latest agent's, or a random few), puts them back by regret insertion or in a random order,
descends, and keeps the best plan (ruin and recreate, with threshold accepting). Its random
numbers come from a fixed seed, so a search that ends by its iteration limit is deterministic. A
deadline may end it earlier; deadlines are read on :func:`time.thread_time`, the CPU time of the
planning thread, so that a loaded machine (or the mission's other threads) slows the search down
without changing where it stops.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cache

import numpy as np

from missionctl.allocation.fleet import Fleet, Layout, Plan
from missionctl.allocation.insertion import regret_insert

__all__ = ["MAX_SEGMENT", "THRESHOLD", "SearchStats", "descend", "improve"]

#: Longest segment moved whole by relocate / or-opt.
MAX_SEGMENT = 3
#: An objective change counts as an improvement below this (objective units).
EPS = 1e-6
#: Threshold accepting: a worse plan within this fraction of the best objective may be kept at
#: the start of :func:`improve` (the threshold shrinks to zero by its last iteration).
THRESHOLD = 0.03


@dataclass(frozen=True)
class _Move:
    gain: float
    kind: str
    args: tuple[int, ...]


def _best(gain: np.ndarray, ok: np.ndarray) -> tuple[int, float]:
    g = np.where(ok, gain, np.inf).ravel()
    if g.size == 0:
        return -1, np.inf
    k = int(np.argmin(g))
    return k, float(g[k])


def _relocate(lay: Layout, sizes: range = range(1, 2)) -> _Move | None:
    fl = lay.fleet
    if lay.gap_owner.size == 0 or lay.node.size == 0:
        return None
    rows = []  # (first slot, size, flip) of every candidate segment
    for n in sizes:
        k = np.arange(lay.node.size - n + 1)
        k = k[(lay.owner[k] == lay.owner[k + n - 1]) & lay.movable[k]]
        for f in (0, 1) if n > 1 else (0,):
            rows.append(np.stack([k, np.full(k.size, n), np.full(k.size, f)], axis=1))
    seg = np.concatenate(rows) if rows else np.zeros((0, 3), dtype=np.int64)
    if seg.size == 0:
        return None
    k0, size, flip = seg[:, 0], seg[:, 1], seg[:, 2]
    k1 = k0 + size - 1
    # Members padded with -2 (no task has that index, and -1 means "start" or "end").
    offs = np.arange(MAX_SEGMENT)
    inside = offs[None, :] < size[:, None]
    members = np.where(inside, lay.node[np.minimum(k0[:, None] + offs, lay.node.size - 1)], -2)
    a = lay.owner[k0]
    m0, m1 = np.maximum(members[:, :-1], 0), np.maximum(members[:, 1:], 0)
    link = inside[:, 1:]
    fwd = np.where(link, fl.D[m0, m1], 0.0).sum(axis=1)
    rev = np.where(link, fl.D[m1, m0], 0.0).sum(axis=1)
    prev, nxt = lay.prev[k0], lay.nxt[k1]
    first, last = lay.node[k0], lay.node[k1]
    removed = fl.leg_in(a, prev, first) + fwd + fl.leg_out(a, last, nxt) - fl.bridge(a, prev, nxt)
    safe = np.maximum(members, 0)
    may: np.ndarray = np.all(fl.allowed[:, safe] | ~inside[None, :, :], axis=2).T  # (S, agents)
    dwell = np.where(inside, fl.dwell[safe], 0.0).sum(axis=1)
    head = np.where(flip == 1, last, first)
    tail = np.where(flip == 1, first, last)
    inner = np.where(flip == 1, rev, fwd)
    own, g_prev, g_next = lay.gap_owner[None, :], lay.gap_prev[None, :], lay.gap_next[None, :]
    added = (
        fl.leg_in(own, g_prev, head[:, None])
        + inner[:, None]
        + fl.leg_out(own, tail[:, None], g_next)
        - lay.gap_cost[None, :]
    )
    same = np.equal(a[:, None], own)
    # A gap touching the segment in its own queue is where it is now, not a move.
    touches = (members[:, :, None] == g_prev[:, None, :]).any(axis=1) | (
        members[:, :, None] == g_next[:, None, :]
    ).any(axis=1)
    ok = may[:, lay.gap_owner] & ~(same & touches) & np.isfinite(added)
    aa = a[:, None]
    gain = lay.delta(
        aa,
        lay.length[aa] - removed[:, None] + np.where(same, added, 0.0),
        lay.busy[aa] - np.where(same, 0.0, dwell[:, None]),
        own,
        lay.length[own] + added,
        lay.busy[own] + dwell[:, None],
    )
    best, g = _best(gain, ok)
    if g >= -EPS:
        return None
    s, gap = divmod(best, lay.gap_owner.size)
    return _Move(g, "relocate", (int(k0[s]), int(size[s]), int(gap), int(flip[s])))


def _swap(lay: Layout) -> _Move | None:
    """Two tasks of different queues trade queues, each going to its best place in the other.

    The best place of task ``j`` in queue ``a`` once ``i`` has left it is either where ``i`` was
    or the best of ``a``'s places not next to ``i``: among the three best places of ``j`` in
    ``a``, at most two touch ``i``, so the three suffice (the SWAP* neighbourhood).
    """
    fl = lay.fleet
    k = np.flatnonzero(lay.movable)
    if k.size < 2:
        return None
    own, node, prev, nxt = lay.owner[k], lay.node[k], lay.prev[k], lay.nxt[k]
    o = own[:, None]
    bridge = fl.bridge(own, prev, nxt)
    in_place = (
        fl.leg_in(o, prev[:, None], node[None, :])
        + fl.leg_out(o, node[None, :], nxt[:, None])
        - bridge[:, None]
    )
    removed = np.diag(in_place).copy()
    g_own = lay.gap_owner
    added = (
        fl.leg_in(g_own[:, None], lay.gap_prev[:, None], node[None, :])
        + fl.leg_out(g_own[:, None], node[None, :], lay.gap_next[:, None])
        - lay.gap_cost[:, None]
    )
    added = np.where(np.isfinite(added), added, np.inf)
    # The three best gaps of each agent for each task: gaps are grouped by agent, so sorting
    # (agent, added) once gives every agent's best gaps in a row.
    n_agents, n_slots = fl.n_agents, k.size
    order = np.lexsort((added, np.repeat(g_own[:, None], n_slots, axis=1)), axis=0)
    first_gap = np.searchsorted(g_own, np.arange(n_agents))
    count = np.bincount(g_own, minlength=n_agents)
    top = np.full((n_agents, 3, n_slots), -1, dtype=np.int64)
    for r in range(3):
        has = count > r
        top[has, r] = order[first_gap[has] + r]
    T = top[own]  # (S, 3, S)
    vals = added[np.maximum(T, 0), np.arange(n_slots)[None, None, :]]
    adj = (lay.gap_prev[np.maximum(T, 0)] == node[:, None, None]) | (
        lay.gap_next[np.maximum(T, 0)] == node[:, None, None]
    )
    vals = np.where(adj | (T < 0), np.inf, vals)
    pick = np.argmin(vals, axis=1)
    away = np.take_along_axis(vals, pick[:, None, :], axis=1)[:, 0, :]
    use_gap = away < in_place
    best = np.where(use_gap, away, in_place)
    gap = np.where(use_gap, np.take_along_axis(T, pick[:, None, :], axis=1)[:, 0, :], -1)
    d_r = best - removed[:, None]  # row slot's queue: its task leaves, the column's arrives
    d_c = d_r.T
    dw = fl.dwell[node]
    ok = (
        (own[:, None] < own[None, :])
        & fl.allowed[own[:, None], node[None, :]]
        & fl.allowed[own[None, :], node[:, None]]
        & np.isfinite(d_r)
        & np.isfinite(d_c)
    )
    if not ok.any():
        return None
    gain = lay.delta(
        o,
        lay.length[own][:, None] + d_r,
        lay.busy[own][:, None] - dw[:, None] + dw[None, :],
        own[None, :],
        lay.length[own][None, :] + d_c,
        lay.busy[own][None, :] - dw[None, :] + dw[:, None],
        distinct=True,
    )
    flat, g = _best(gain, ok)
    if g >= -EPS:
        return None
    i, j = divmod(flat, n_slots)
    return _Move(g, "swap", (int(k[i]), int(k[j]), int(gap[i, j]), int(gap[j, i])))


@dataclass(frozen=True)
class _Routes:
    """The plan as padded arrays: nodes, prefix lengths, inner suffix lengths, prefix dwell."""

    lens: np.ndarray
    node: np.ndarray  # (A, L) task or -1
    pre: np.ndarray  # (A, L + 1): start .. node[p - 1]
    suf: np.ndarray  # (A, L + 1): node[p] .. last, inner legs only
    dw: np.ndarray  # (A, L + 1): dwell of node[:p]
    fwd: np.ndarray  # (A, L): inner legs forward, cumulative from 0
    rev: np.ndarray  # (A, L): inner legs backward, cumulative from 0

    @classmethod
    def of(cls, fl: Fleet, plan: Plan) -> _Routes:
        n_agents = fl.n_agents
        lens = np.array([len(q) for q in plan], dtype=np.int64)
        width = int(lens.max(initial=0))
        node = np.full((n_agents, max(width, 1)), -1, dtype=np.int64)
        for a, q in enumerate(plan):
            node[a, : len(q)] = q
        valid = node >= 0
        safe = np.maximum(node, 0)
        first = np.where(lens > 0, fl.starts[np.arange(n_agents), safe[:, 0]], 0.0)
        inner_ok = valid[:, 1:] & valid[:, :-1]
        inner = np.where(inner_ok, fl.D[safe[:, :-1], safe[:, 1:]], 0.0)
        back = np.where(inner_ok, fl.D[safe[:, 1:], safe[:, :-1]], 0.0)
        legs = np.concatenate([first[:, None], inner], axis=1)
        pre = np.concatenate([np.zeros((n_agents, 1)), np.cumsum(legs, axis=1)], axis=1)
        pre = pre[:, : width + 1]
        tot = inner.sum(axis=1, keepdims=True)
        cum = np.concatenate([np.zeros((n_agents, 1)), np.cumsum(inner, axis=1)], axis=1)
        suf = np.concatenate([tot - cum, np.zeros((n_agents, 1))], axis=1)[:, : width + 1]
        fwd = cum[:, : max(width, 1)]
        rev = np.concatenate([np.zeros((n_agents, 1)), np.cumsum(back, axis=1)], axis=1)
        rev = rev[:, : max(width, 1)]
        dwl = np.where(valid, fl.dwell[safe], 0.0)
        dw = np.concatenate([np.zeros((n_agents, 1)), np.cumsum(dwl, axis=1)], axis=1)
        return cls(lens, node, pre, suf, dw[:, : width + 1], fwd, rev)


def _two_opt_star(lay: Layout, R: _Routes) -> _Move | None:
    fl = lay.fleet
    n_agents = fl.n_agents
    if n_agents < 2:
        return None
    width = R.node.shape[1]
    lens, fixed = R.lens, fl.fixed
    # ok[x, r, p]: agent x may take every task of queue r from position p on.
    allowed = fl.allowed[:, np.maximum(R.node, 0)] | (R.node < 0)[None, :, :]
    ok_tail = np.concatenate(
        [
            np.logical_and.accumulate(allowed[:, :, ::-1], axis=2)[:, :, ::-1],
            np.ones((n_agents, n_agents, 1), dtype=bool),
        ],
        axis=2,
    )[:, :, : width + 1]
    a, b = np.triu_indices(n_agents, 1)
    p = np.arange(width + 1)
    A, B, P, Q = (
        np.broadcast_to(x, (a.size, width + 1, width + 1))
        for x in (a[:, None, None], b[:, None, None], p[None, :, None], p[None, None, :])
    )
    valid = (fixed[A] <= P) & (lens[A] >= P) & (fixed[B] <= Q) & (lens[B] >= Q)
    valid &= ~((lens[A] == P) & (lens[B] == Q))
    Pc, Qc = np.minimum(P, width), np.minimum(Q, width)
    valid &= ok_tail[A, B, Qc] & ok_tail[B, A, Pc]
    if not valid.any():
        return None
    A, B, P, Q = A[valid], B[valid], P[valid], Q[valid]

    def at(r: np.ndarray, i: np.ndarray) -> np.ndarray:
        inside = (i >= 0) & (i < lens[r])
        return np.where(inside, R.node[r, np.clip(i, 0, width - 1)], -1)

    last_a, last_b = at(A, P - 1), at(B, Q - 1)
    first_a, first_b = at(A, P), at(B, Q)
    end_a, end_b = at(A, lens[A] - 1), at(B, lens[B] - 1)
    len_a = (
        R.pre[A, P]
        + fl.bridge(A, last_a, first_b)
        + R.suf[B, Q]
        + np.where(first_b >= 0, fl.home[A, np.maximum(end_b, 0)], 0.0)
    )
    len_b = (
        R.pre[B, Q]
        + fl.bridge(B, last_b, first_a)
        + R.suf[A, P]
        + np.where(first_a >= 0, fl.home[B, np.maximum(end_a, 0)], 0.0)
    )
    busy_a = R.dw[A, P] + (R.dw[B, lens[B]] - R.dw[B, Q])
    busy_b = R.dw[B, Q] + (R.dw[A, lens[A]] - R.dw[A, P])
    gain = lay.delta(A, len_a, busy_a, B, len_b, busy_b, distinct=True)
    k, g = _best(gain, np.isfinite(gain))
    if g >= -EPS:
        return None
    return _Move(g, "2opt*", (int(A[k]), int(B[k]), int(P[k]), int(Q[k])))


@cache
def _pairs(width: int) -> tuple[np.ndarray, np.ndarray]:
    return np.triu_indices(width, 1)


def _two_opt(lay: Layout, R: _Routes) -> _Move | None:
    fl = lay.fleet
    width = R.node.shape[1]
    if width < 2:
        return None
    i, j = _pairs(width)
    a = np.repeat(np.arange(fl.n_agents), i.size)
    i, j = np.tile(i, fl.n_agents), np.tile(j, fl.n_agents)
    keep = (i >= fl.fixed[a]) & (j < R.lens[a])
    if not keep.any():
        return None
    a, i, j = a[keep], i[keep], j[keep]
    node = R.node
    prev = np.where(i > 0, node[a, np.maximum(i - 1, 0)], -1)
    nxt = np.where(j < R.lens[a] - 1, node[a, np.minimum(j + 1, width - 1)], -1)
    ni, nj = node[a, i], node[a, j]
    old = fl.leg_in(a, prev, ni) + (R.fwd[a, j] - R.fwd[a, i]) + fl.leg_out(a, nj, nxt)
    new = fl.leg_in(a, prev, nj) + (R.rev[a, j] - R.rev[a, i]) + fl.leg_out(a, ni, nxt)
    length = lay.length[a] + new - old
    gain = lay.delta(a, length, lay.busy[a], a, length, lay.busy[a])
    k, g = _best(gain, np.isfinite(gain))
    if g >= -EPS:
        return None
    return _Move(g, "2opt", (int(a[k]), int(i[k]), int(j[k])))


def _apply(lay: Layout, move: _Move) -> Plan:
    plan = [list(q) for q in lay.plan]
    if move.kind == "relocate":
        k0, size, g, flip = move.args
        a, p = int(lay.owner[k0]), int(lay.pos[k0])
        seg = plan[a][p : p + size]
        if flip:
            seg = seg[::-1]
        b, at = int(lay.gap_owner[g]), int(lay.gap_pos[g])
        del plan[a][p : p + size]
        if b == a and at > p:
            at -= size
        plan[b][at:at] = seg
    elif move.kind == "swap":
        k1, k2, g1, g2 = move.args
        a, b = int(lay.owner[k1]), int(lay.owner[k2])
        p, q = int(lay.pos[k1]), int(lay.pos[k2])
        t1, t2 = plan[a].pop(p), plan[b].pop(q)

        def place(gap: int, here: int) -> int:
            if gap < 0:
                return here
            at = int(lay.gap_pos[gap])
            return at - 1 if at > here else at

        plan[a].insert(place(g1, p), t2)
        plan[b].insert(place(g2, q), t1)
    elif move.kind == "2opt*":
        a, b, p, q = move.args
        plan[a], plan[b] = plan[a][:p] + plan[b][q:], plan[b][:q] + plan[a][p:]
    else:
        a, i, j = move.args
        plan[a][i : j + 1] = plan[a][i : j + 1][::-1]
    return plan


def moves(lay: Layout, *, full: bool = True) -> list[_Move]:
    """The best improving move of each family (none if no move improves).

    Cheaper and more often useful families come first: single relocations and swaps; then
    segments of 2 to :data:`MAX_SEGMENT` tasks; then tail exchanges and reversals. A tier is
    priced only when the ones before it find nothing.
    """
    found = [m for m in (_relocate(lay), _swap(lay)) if m is not None]
    if found:
        return found
    seg = _relocate(lay, range(2, MAX_SEGMENT + 1))
    if seg is not None or not full:
        return [seg] if seg is not None else []
    routes = _Routes.of(lay.fleet, lay.plan)
    return [m for m in (_two_opt_star(lay, routes), _two_opt(lay, routes)) if m is not None]


def descend(
    fleet: Fleet,
    plan: Plan,
    *,
    deadline: float = float("inf"),
    max_moves: int = 10_000,
    full: bool = True,
) -> Plan:
    """Best-improvement local search until no move improves the objective.

    ``deadline`` is a :func:`time.thread_time` value: the search stops at the first step past it.
    """
    plan = [list(q) for q in plan]
    for _ in range(max_moves):
        lay = Layout.of(fleet, plan)
        found = moves(lay, full=full)
        if not found or time.thread_time() > deadline:
            return plan
        plan = _apply(lay, min(found, key=lambda m: m.gain))
    return plan


@dataclass(frozen=True)
class SearchStats:
    """What :func:`improve` did: iterations run, improvements kept, and why it stopped."""

    iterations: int
    improvements: int
    stopped: str


def _ruin(fleet: Fleet, plan: Plan, rng: np.random.Generator, sym: np.ndarray) -> list[int]:
    """A few movable tasks to take out: related ones, some of the latest agent's, or random."""
    movable = [t for a, q in enumerate(plan) for t in q[int(fleet.fixed[a]) :]]
    size = int(rng.integers(2, max(2, min(len(movable), 3 + len(movable) // 3)) + 1))
    size = min(size, len(movable))
    pick = rng.uniform()
    if pick < 0.6:
        # A task and its nearest movable neighbours; a third of the time the task is one of the
        # agent that finishes last, where the makespan is decided.
        late = int(np.argmax(fleet.finishes(plan)))
        pool = plan[late][int(fleet.fixed[late]) :] if pick < 0.2 else []
        pool = pool or movable
        seed_task = pool[int(rng.integers(len(pool)))]
        return sorted(sorted(movable, key=lambda t: (sym[seed_task, t], t))[:size])
    return sorted(movable[int(i)] for i in rng.choice(len(movable), size=size, replace=False))


def improve(
    fleet: Fleet,
    plan: Plan,
    *,
    iterations: int,
    deadline: float = float("inf"),
    seed: int = 0,
) -> tuple[Plan, SearchStats]:
    """Descend, then ruin and recreate up to ``iterations`` times; the best plan seen wins.

    A rebuilt plan replaces the current one if its objective is below the current one's plus a
    threshold that shrinks linearly to zero (threshold accepting), so that the search can leave
    a local optimum early on.
    """
    best = descend(fleet, plan, deadline=deadline)
    best_j = fleet.objective(best)
    current, current_j = best, best_j
    if sum(len(q) - int(fleet.fixed[a]) for a, q in enumerate(best)) < 2:
        return best, SearchStats(0, 0, "converged")
    rng = np.random.default_rng(seed)
    sym = np.minimum(fleet.D, fleet.D.T)
    kept = 0
    for it in range(iterations):
        if time.thread_time() > deadline:
            return descend(fleet, best, deadline=deadline), SearchStats(it, kept, "deadline")
        out = _ruin(fleet, current, rng, sym)
        gone = set(out)
        ruined = [
            q[: int(fleet.fixed[a])] + [t for t in q[int(fleet.fixed[a]) :] if t not in gone]
            for a, q in enumerate(current)
        ]
        if rng.uniform() < 0.5:
            noise = rng.uniform(0.8, 1.2, size=len(out))
            rebuilt, _ = regret_insert(fleet, ruined, out, noise=noise)
        else:
            order = [out[int(i)] for i in rng.permutation(len(out))]
            rebuilt, _ = regret_insert(fleet, ruined, order, in_order=True)
        # Tail exchanges and reversals rarely pay within an iteration; the last descent has them.
        cand = descend(fleet, rebuilt, deadline=deadline, full=False)
        j = fleet.objective(cand)
        if j < current_j + THRESHOLD * best_j * (1.0 - it / iterations):
            current, current_j = cand, j
        if j < best_j - EPS:
            best, best_j, kept = cand, j, kept + 1
    return descend(fleet, best, deadline=deadline), SearchStats(iterations, kept, "iterations")
