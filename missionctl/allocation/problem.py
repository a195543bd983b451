"""One round of a queue policy as a :class:`~missionctl.allocation.fleet.Fleet`: the arrays, the
kept heads, the agents' homes, and the incumbent queues.

The tasks of the fleet are the announced ones followed by the kept ones (tasks in execution stay
with their agent, fixed at the head of its queue). An agent with a home (``AgentState.home_m``)
flies back there after its queue; the lengths to it come from the same cost oracle as the bids
(one column per home). Where a home cannot be reached, that agent's route is planned open.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from missionctl.allocation.fleet import MAKESPAN_WEIGHT, Fleet, Plan
from missionctl.allocation.oracle import CostOracle
from missionctl.allocation.policy import RoundProblem
from missionctl.allocation.state import AgentState, TaskState

__all__ = ["RoundFleet", "home_lengths", "round_fleet"]


@dataclass(frozen=True, eq=False)
class RoundFleet:
    """A round's fleet with the ids behind its indices.

    ``tasks`` are the fleet's tasks (announced, then kept); ``n_announced`` of them were announced.
    ``heads[a]`` is agent ``a``'s kept task index, or None.
    """

    fleet: Fleet
    agents: tuple[AgentState, ...]
    tasks: tuple[TaskState, ...]
    n_announced: int
    heads: tuple[int | None, ...]

    def empty_plan(self) -> Plan:
        """Every agent's kept task alone."""
        return [[] if h is None else [h] for h in self.heads]

    def incumbent(self) -> tuple[Plan, list[int]]:
        """The agents' current queues (``AgentState.queue``) as a plan, and the new tasks.

        A queued task that is no longer announced (finished, cancelled), that its agent may not
        take now, or that an earlier agent already holds, is dropped; the announced tasks in no
        queue are returned as new, in announced order.
        """
        index = {t.id: k for k, t in enumerate(self.tasks[: self.n_announced])}
        taken: set[int] = set()
        plan = self.empty_plan()
        for a, agent in enumerate(self.agents):
            for tid in agent.queue:
                k = index.get(tid)
                if k is None or k in taken or not self.fleet.allowed[a, k]:
                    continue
                plan[a].append(k)
                taken.add(k)
        new = [k for k in range(self.n_announced) if k not in taken]
        return plan, new

    def queues(self, plan: Plan) -> dict[str, tuple[str, ...]]:
        """Each agent's queue of announced task ids (kept heads left out: the round adds them)."""
        return {
            agent.name: tuple(self.tasks[k].id for k in q if k < self.n_announced)
            for agent, q in zip(self.agents, plan, strict=True)
        }


def home_lengths(
    oracle: CostOracle, agents: Sequence[AgentState], tasks: Sequence[TaskState]
) -> tuple[np.ndarray, np.ndarray]:
    """Lengths from every task to each agent's home, and from each agent to its home [m].

    Zero for an agent without a home (an open route) or whose home some task cannot reach. An
    oracle that knows only the round's bids (the mission's: the agents bid, and the
    coordinator knows task-to-task lengths) has no length from an agent to its home; the
    straight line, a lower bound, stands in for it (it counts only for an agent with no task).
    """
    home = np.zeros((len(agents), len(tasks)))
    now = np.zeros(len(agents))
    for a, agent in enumerate(agents):
        if agent.home_m is None:
            continue
        goal = TaskState(id=f"{agent.name} home", location_m=agent.home_m)
        col = oracle.tasks_to_task(tasks, goal) if tasks else np.zeros(0)
        if not np.isfinite(col).all():
            continue
        here = float(oracle.agent_to_task(agent, goal))
        home[a] = col
        now[a] = here if math.isfinite(here) else math.dist(agent.position_m, agent.home_m)
    return home, now


def round_fleet(
    problem: RoundProblem,
    *,
    weight: float = MAKESPAN_WEIGHT,
    cap_s: float = math.inf,
) -> RoundFleet:
    """The fleet of one round: announced and kept tasks, lengths, homes, capabilities."""
    every, D = problem.task_lengths()
    index = {t.id: k for k, t in enumerate(every)}
    n_ann = len(problem.tasks)
    agents = problem.agents
    starts = np.full((len(agents), len(every)), np.inf)
    starts[:, :n_ann] = problem.lengths_m
    allowed = np.zeros_like(starts, dtype=bool)
    allowed[:, :n_ann] = np.isfinite(problem.lengths_m)
    heads: list[int | None] = []
    ready = np.zeros(len(agents))
    for a, agent in enumerate(agents):
        kept = problem.kept.get(agent.name)
        if kept is None:
            heads.append(None)
            continue
        k = index[kept.id]
        heads.append(k)
        allowed[a, k] = True
        if agent.busy_s is not None:
            starts[a, k] = 0.0
            ready[a] = agent.busy_s - kept.dwell_s
        else:
            starts[a, k] = problem.oracle.agent_to_task(agent, kept)
    home, home_now = home_lengths(problem.oracle, agents, every)
    fleet = Fleet.make(
        starts,
        D,
        allowed=allowed,
        home=home,
        home_now=home_now,
        speed=np.array([a.speed_mps for a in agents], dtype=float),
        scale=problem.scale,
        dwell=np.array([t.dwell_s for t in every], dtype=float),
        fixed=[0 if h is None else 1 for h in heads],
        ready=ready,
        weight=weight,
        cap_s=cap_s,
    )
    return RoundFleet(fleet, agents, every, n_ann, tuple(heads))
