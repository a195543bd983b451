"""What the auction knows about agents and tasks in one round: small frozen value objects.

The mission coordinator builds these from its live view of the fleet and the task pool; the
planning CLI builds them from a mission's start state (:func:`agent_state`, :func:`task_state`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from missionctl.spec.model import Agent, Task, Vec3

__all__ = ["AT_HOME", "AgentState", "TaskState", "agent_state", "capable", "task_state"]


@dataclass(frozen=True)
class AgentState:
    """An agent as a bidder.

    Parameters
    ----------
    name : str
        The agent's unique name.
    position_m : Vec3
        Where the agent is now, ENU world frame [m].
    capabilities : frozenset of str
        What the agent carries; a task's ``requires`` must be in it for the agent to bid.
    speed_mps : float
        Cruise speed [m/s]; ``bid: time`` divides path length by it.
    cost_scale : float
        Multiplies every bid the agent makes (a dearer or more fragile agent bids higher).
    queue : tuple of str
        The agent's current ordered queue of task ids (head first), as awarded last round.
    executing : str or None
        The task whose execution has begun, if any. It is the head of ``queue`` when set.
    home_m : Vec3 or None
        Where the agent flies when its work is done, ENU [m]; queue policies plan its route back
        there. None: its route ends at its last task (an open route).
    busy_s : float or None
        Time until it has finished its task in execution [s], if known. None: from its position
        at cruise speed plus the task's whole dwell.
    """

    name: str
    position_m: Vec3
    capabilities: frozenset[str] = frozenset()
    speed_mps: float = 1.0
    cost_scale: float = 1.0
    queue: tuple[str, ...] = ()
    executing: str | None = None
    home_m: Vec3 | None = None
    busy_s: float | None = None


@dataclass(frozen=True)
class TaskState:
    """A task as the auctioneer sees it.

    Parameters
    ----------
    id : str
        The task's unique id.
    location_m : Vec3
        The inspection point, ENU world frame [m].
    requires : str or None
        A capability an agent must have to bid on the task.
    priority : float
        Urgency (>= 0); weighted into the profit by ``auction.priority_weight``.
    dwell_s : float
        Time spent at the task once there [s]; counts in planned makespans.
    """

    id: str
    location_m: Vec3
    requires: str | None = None
    priority: float = 0.0
    dwell_s: float = 0.0


#: The condition of a default behaviour that brings the agent back to its start (DESIGN.md: when
#: no task has been allocated for a while, the agent returns home, lands and waits).
AT_HOME = "At home"


def agent_state(agent: Agent, *, position_m: Vec3 | None = None) -> AgentState:
    """The bidder view of a mission agent, at ``position_m`` (default: its start).

    Its home is its start if its library's default behaviour returns home (its goal has
    ``At home``, as the reference library's does); otherwise its routes are open.
    """
    returns = AT_HOME in agent.library.default_goal
    return AgentState(
        name=agent.name,
        position_m=agent.start_m if position_m is None else position_m,
        capabilities=agent.capabilities,
        speed_mps=agent.speed_mps,
        cost_scale=agent.cost_scale,
        home_m=agent.start_m if returns else None,
    )


def task_state(task: Task) -> TaskState:
    """The auctioneer view of a mission task."""
    return TaskState(
        id=task.id,
        location_m=task.location_m,
        requires=task.requires,
        priority=task.priority,
        dwell_s=task.dwell_s,
    )


def capable(agents: Sequence[AgentState], tasks: Sequence[TaskState]) -> np.ndarray:
    """Boolean (n_agents, n_tasks): the agent has the capability the task ``requires``."""
    out = np.ones((len(agents), len(tasks)), dtype=bool)
    needs = [t.requires for t in tasks]
    # One column block per distinct requirement: a fleet has few capabilities, a round many tasks.
    for need in {n for n in needs if n is not None}:
        cols = np.array([n == need for n in needs])
        has = np.array([need in a.capabilities for a in agents], dtype=bool)
        out[np.ix_(~has, cols)] = False
    return out
