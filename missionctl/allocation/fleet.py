"""A fleet's routing problem for one round: the arrays, the plan objective, and queue layouts.

The queue policies (``bundle``, ``routing``) plan each agent's ordered queue of tasks. A queue is a
list of task indices into the round's length matrices; agent ``a`` starts where it is (row
``starts[a]``), visits its queue and, if it returns home when its work is done, flies home
(row ``home[a]``, lengths from every task to its home). An *open* route (an agent whose default
behaviour does not return home) has a zero home row. An agent with an empty queue still has its
way home from where it is (``home_now[a]``).

- An agent's *length* is the path length of that route [m]; its *finish* is length / speed plus the
  dwell times of its queue [s]; the plan's *makespan* is the latest finish.
- The plan's *cost* is the sum of the lengths times each agent's bid scale (metres or seconds,
  times ``cost_scale``: the unit of the bids).
- The *objective* is ``weight * makespan + cost + PENALTY * sum(max(0, finish - cap_s))``:
  ``objective: makespan`` weighs the makespan by :data:`MAKESPAN_WEIGHT` bid units per second
  (so the mission ends as early as possible, and distance decides among plans that end as early)
  and has no cap; ``objective: distance`` has weight 0 and caps every finish (the bound of
  :mod:`missionctl.allocation.bundle`). The penalty makes a plan over the cap always worse than
  any plan within it, while a search may still pass through it.

:class:`Layout` lays a plan's queues end to end in flat arrays (owner, position, neighbours, the
cost of the legs into and out of each task) so that the moves of :mod:`missionctl.allocation.search`
price every candidate at once with numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["MAKESPAN_WEIGHT", "PENALTY", "Fleet", "Layout", "Plan"]

#: ``objective: makespan``: bid units one second of makespan is worth. Large, so that the
#: makespan comes first and the cost decides between plans that end (nearly) as early: saving
#: one second is worth 100 m more flight at ``bid: distance``.
MAKESPAN_WEIGHT = 100.0
#: Objective units per second of a finish beyond ``cap_s``: more than any cost can make up.
PENALTY = 1e7

Plan = list[list[int]]


@dataclass(frozen=True, eq=False)
class Fleet:
    """One round's routing problem (every array in metres, seconds or bid units per metre).

    Parameters
    ----------
    starts : array (n_agents, n)
        Lengths from each agent's position to every task [m]; ``inf`` if unreachable.
    D : array (n, n)
        Task-to-task lengths [m].
    home : array (n_agents, n)
        Lengths from every task to each agent's home [m]; zeros for an open route.
    home_now : array (n_agents,)
        Length from each agent's position to its home [m] (its route with an empty queue).
    speed : array (n_agents,)
        Cruise speeds [m/s].
    scale : array (n_agents,)
        Bid units per metre of each agent.
    dwell : array (n,)
        Dwell time at each task [s].
    allowed : array of bool (n_agents, n)
        Who may take which task (capability, reachability, the kept heads).
    fixed : array of int (n_agents,)
        How many head tasks of each queue may not move (1 for a task in execution).
    ready : array (n_agents,)
        Added to each agent's finish [s]: an agent whose task in execution ends at a known time
        has that task's leg at length 0 and ``ready = time left - its dwell``.
    weight : float
        Objective units per second of makespan.
    cap_s : float
        The latest allowed finish of any agent [s] (``inf``: none).
    """

    starts: np.ndarray
    D: np.ndarray
    home: np.ndarray
    home_now: np.ndarray
    speed: np.ndarray
    scale: np.ndarray
    dwell: np.ndarray
    allowed: np.ndarray
    fixed: np.ndarray
    ready: np.ndarray
    weight: float = MAKESPAN_WEIGHT
    cap_s: float = math.inf

    @classmethod
    def make(
        cls,
        starts: np.ndarray,
        D: np.ndarray,
        *,
        allowed: np.ndarray | None = None,
        home: np.ndarray | None = None,
        home_now: np.ndarray | None = None,
        speed: np.ndarray | None = None,
        scale: np.ndarray | None = None,
        dwell: np.ndarray | None = None,
        fixed: Sequence[int] | np.ndarray | None = None,
        ready: np.ndarray | None = None,
        weight: float = MAKESPAN_WEIGHT,
        cap_s: float = math.inf,
    ) -> Fleet:
        """A fleet with defaults: open routes, speed 1, scale 1, no dwell, nothing fixed."""
        starts = np.asarray(starts, dtype=float)
        n_agents, n = starts.shape
        D = np.asarray(D, dtype=float)
        if allowed is None:
            allowed = np.isfinite(starts)
        return cls(
            starts=starts,
            D=D,
            home=np.zeros((n_agents, n)) if home is None else np.asarray(home, dtype=float),
            home_now=np.zeros(n_agents) if home_now is None else np.asarray(home_now, dtype=float),
            speed=np.ones(n_agents) if speed is None else np.asarray(speed, dtype=float),
            scale=np.ones(n_agents) if scale is None else np.asarray(scale, dtype=float),
            dwell=np.zeros(n) if dwell is None else np.asarray(dwell, dtype=float),
            allowed=np.asarray(allowed, dtype=bool),
            fixed=np.zeros(n_agents, dtype=np.int64)
            if fixed is None
            else np.asarray(fixed, dtype=np.int64),
            ready=np.zeros(n_agents) if ready is None else np.asarray(ready, dtype=float),
            weight=float(weight),
            cap_s=float(cap_s),
        )

    def with_objective(self, weight: float, cap_s: float) -> Fleet:
        """The same fleet under another objective."""
        return Fleet(
            self.starts,
            self.D,
            self.home,
            self.home_now,
            self.speed,
            self.scale,
            self.dwell,
            self.allowed,
            self.fixed,
            self.ready,
            float(weight),
            float(cap_s),
        )

    @property
    def n_agents(self) -> int:
        return int(self.starts.shape[0])

    # -- evaluation --------------------------------------------------------------------------
    def route_length(self, a: int, queue: Sequence[int]) -> float:
        """Agent ``a``'s route length [m]: to its queue, along it, and home."""
        if len(queue) == 0:
            return float(self.home_now[a])
        q = np.asarray(queue, dtype=np.int64)
        inner = float(self.D[q[:-1], q[1:]].sum()) if q.size > 1 else 0.0
        return float(self.starts[a, q[0]]) + inner + float(self.home[a, q[-1]])

    def lengths(self, plan: Plan) -> np.ndarray:
        return np.array([self.route_length(a, q) for a, q in enumerate(plan)])

    def busy(self, plan: Plan) -> np.ndarray:
        """Dwell time of each queue [s]."""
        return np.array([float(self.dwell[np.asarray(q, dtype=np.int64)].sum()) for q in plan])

    def finishes(self, plan: Plan) -> np.ndarray:
        """When each agent is done (home, for a route that returns) [s]."""
        return self.ready + self.lengths(plan) / self.speed + self.busy(plan)

    def makespan(self, plan: Plan) -> float:
        return float(self.finishes(plan).max(initial=0.0))

    def cost(self, plan: Plan) -> float:
        """Total route cost in bid units."""
        return float((self.lengths(plan) * self.scale).sum())

    def objective(self, plan: Plan) -> float:
        return self.score(self.lengths(plan), self.busy(plan))

    def score(self, lengths: np.ndarray, busy: np.ndarray) -> float:
        """The objective of a plan with these route lengths and dwell totals."""
        finish = self.ready + lengths / self.speed + busy
        over = np.maximum(finish - self.cap_s, 0.0).sum() if math.isfinite(self.cap_s) else 0.0
        span = self.weight * finish.max(initial=0.0) if self.weight else 0.0
        return float(span + (lengths * self.scale).sum() + PENALTY * over)

    # -- edges -------------------------------------------------------------------------------
    def leg_in(self, agents: np.ndarray, prev: np.ndarray, tasks: np.ndarray) -> np.ndarray:
        """Lengths into ``tasks`` from ``prev`` (a task, or -1: the agent's position); broadcast."""
        from_start = self.starts[agents, tasks]
        from_task = self.D[np.maximum(prev, 0), tasks]
        return np.where(prev < 0, from_start, from_task)

    def leg_out(self, agents: np.ndarray, tasks: np.ndarray, nxt: np.ndarray) -> np.ndarray:
        """Lengths from ``tasks`` to ``nxt`` (a task, or -1: home or the open end); broadcast."""
        to_home = self.home[agents, tasks]
        to_task = self.D[tasks, np.maximum(nxt, 0)]
        return np.where(nxt < 0, to_home, to_task)

    def bridge(self, agents: np.ndarray, prev: np.ndarray, nxt: np.ndarray) -> np.ndarray:
        """Length of the leg from ``prev`` to ``nxt`` (either may be -1); broadcast."""
        p, q = np.maximum(prev, 0), np.maximum(nxt, 0)
        mid = self.D[p, q]
        out = np.where(prev < 0, self.starts[agents, q], mid)
        out = np.where(nxt < 0, self.home[agents, p], out)
        return np.where((prev < 0) & (nxt < 0), self.home_now[agents], out)


@dataclass(frozen=True, eq=False)
class Layout:
    """A plan's queues end to end: per task slot its owner, position and neighbours.

    ``node[k]`` is the task in flat slot ``k``; ``owner[k]`` its agent; ``prev[k]``/``nxt[k]`` the
    tasks before and after it (-1: the agent's start / the route's end); ``movable[k]`` whether it
    may leave its place. ``length``, ``busy`` and ``finish`` are per agent. The *gaps* are the
    places a task can be inserted: ``gap_owner``, ``gap_prev``, ``gap_next`` and ``gap_pos`` (the
    index in the queue), only at or after each queue's fixed head.
    """

    fleet: Fleet
    plan: Plan
    node: np.ndarray
    owner: np.ndarray
    pos: np.ndarray
    prev: np.ndarray
    nxt: np.ndarray
    movable: np.ndarray
    first: np.ndarray
    length: np.ndarray
    busy: np.ndarray
    finish: np.ndarray
    gap_owner: np.ndarray
    gap_pos: np.ndarray
    gap_prev: np.ndarray
    gap_next: np.ndarray
    gap_cost: np.ndarray
    top_finish: np.ndarray
    top_agent: np.ndarray

    @classmethod
    def of(cls, fleet: Fleet, plan: Plan) -> Layout:
        n_agents = fleet.n_agents
        lens = np.array([len(q) for q in plan], dtype=np.int64)
        node = np.fromiter((t for q in plan for t in q), dtype=np.int64, count=int(lens.sum()))
        owner = np.repeat(np.arange(n_agents), lens)
        first = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
        pos = np.arange(node.size) - first[owner]
        prev = np.where(pos > 0, np.roll(node, 1), -1)
        nxt = np.where(pos < lens[owner] - 1, np.roll(node, -1), -1)
        movable = pos >= fleet.fixed[owner]
        legs = fleet.leg_in(owner, prev, node)
        length = np.bincount(owner, weights=legs, minlength=n_agents)
        last = nxt < 0
        length += np.bincount(
            owner[last], weights=fleet.home[owner[last], node[last]], minlength=n_agents
        )
        empty = lens == 0
        length[empty] = fleet.home_now[empty]
        busy = np.bincount(owner, weights=fleet.dwell[node], minlength=n_agents)
        finish = fleet.ready + length / fleet.speed + busy
        # Gaps: queue a has len + 1 places; those before its fixed head are not offered.
        g_owner = np.repeat(np.arange(n_agents), lens + 1)
        g_pos = np.arange(g_owner.size) - np.repeat(first + np.arange(n_agents), lens + 1)
        keep = g_pos >= fleet.fixed[g_owner]
        g_owner, g_pos = g_owner[keep], g_pos[keep]
        k = first[g_owner] + g_pos
        safe = np.clip(k, 0, max(node.size - 1, 0))
        g_prev = np.where(g_pos > 0, node[np.clip(k - 1, 0, None)] if node.size else -1, -1)
        g_next = np.where(g_pos < lens[g_owner], node[safe] if node.size else -1, -1)
        g_cost = fleet.bridge(g_owner, g_prev, g_next)
        top = np.argsort(-finish, kind="stable")[:3]
        pad = 3 - top.size
        top_finish = np.concatenate([finish[top], np.zeros(pad)])
        top_agent = np.concatenate([top, -np.ones(pad, dtype=np.int64)])
        return cls(
            fleet=fleet,
            plan=plan,
            node=node,
            owner=owner,
            pos=pos,
            prev=prev,
            nxt=nxt,
            movable=movable,
            first=first,
            length=length,
            busy=busy,
            finish=finish,
            gap_owner=g_owner,
            gap_pos=g_pos,
            gap_prev=g_prev,
            gap_next=g_next,
            gap_cost=g_cost,
            top_finish=top_finish,
            top_agent=top_agent,
        )

    def others_max(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """The latest finish among agents other than ``a`` and ``b`` (broadcast; 0 if none)."""
        return self._others[a, b]

    @property
    def _others(self) -> np.ndarray:
        # (n_agents, n_agents): the latest finish of the agents other than the pair, from the
        # three latest finishes (at most two of them belong to the pair).
        cached = self.__dict__.get("_others_cache")
        if cached is None:
            n = self.fleet.n_agents
            a = np.arange(n)[:, None]
            b = np.arange(n)[None, :]
            vals, idx = self.top_finish, self.top_agent
            cached = np.where((idx[2] != a) & (idx[2] != b), vals[2], 0.0)
            cached = np.where((idx[1] != a) & (idx[1] != b), vals[1], cached)
            cached = np.where((idx[0] != a) & (idx[0] != b), vals[0], cached)
            object.__setattr__(self, "_others_cache", cached)
        return cached

    def delta(
        self,
        a: np.ndarray,
        len_a: np.ndarray,
        busy_a: np.ndarray,
        b: np.ndarray,
        len_b: np.ndarray,
        busy_b: np.ndarray,
        *,
        distinct: bool = False,
    ) -> np.ndarray:
        """Objective change when agents ``a`` and ``b`` get these lengths and dwell totals.

        Broadcast over candidate moves; ``a == b`` is a move within one queue (then ``len_b``
        and ``busy_b`` are ignored). ``distinct`` promises ``a != b`` everywhere.
        """
        fl = self.fleet
        fa = fl.ready[a] + len_a / fl.speed[a] + busy_a
        fb = fl.ready[b] + len_b / fl.speed[b] + busy_b
        cost = (len_a - self.length[a]) * fl.scale[a]
        if distinct:
            cost = cost + (len_b - self.length[b]) * fl.scale[b]
            same: np.ndarray | None = None
        else:
            same = a == b
            fb = np.where(same, 0.0, fb)
            cost = cost + np.where(same, 0.0, (len_b - self.length[b]) * fl.scale[b])
        out = cost
        if fl.weight:
            makespan = np.maximum(self.others_max(a, b), np.maximum(fa, fb))
            out = out + fl.weight * (makespan - float(self.top_finish[0]))
        if math.isfinite(fl.cap_s):
            cap = fl.cap_s
            pen = np.maximum(fa - cap, 0.0) - np.maximum(self.finish[a] - cap, 0.0)
            other = np.maximum(fb - cap, 0.0) - np.maximum(self.finish[b] - cap, 0.0)
            pen = pen + (other if same is None else np.where(same, 0.0, other))
            out = out + PENALTY * pen
        return np.where(np.isfinite(out), out, np.inf)
