"""A round-by-round playout of a policy on planned values: a planning estimate, not a simulator.

Agents fly straight along planned path lengths at their cruise speed, dwell, and are otherwise
ideal (no takeoff, no faults, no link loss). A round runs at the start and whenever an agent
finishes a task; an agent that gets a queue starts its head at once (execution begins at award, so
it is kept from then on). It lets policies be compared on whole missions, for example ``bundle``'s
planned queues against ``reactive`` rounds, before running the dry-run simulator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from missionctl.allocation.oracle import CostOracle
from missionctl.allocation.policy import AllocationPolicy
from missionctl.allocation.round import run_round
from missionctl.allocation.state import AgentState, TaskState

__all__ = ["PlayoutResult", "playout"]


@dataclass(frozen=True)
class PlayoutResult:
    """Totals of a playout.

    Attributes
    ----------
    distance_m : float
        Total path length flown to the tasks (no return home) [m].
    makespan_s : float
        When the last agent was done [s]: home again for an agent with a home
        (``AgentState.home_m``), at its last task otherwise.
    agent_distance_m : dict of str to float
        Length flown by each agent [m].
    done : dict of str to tuple of str
        The tasks each agent finished, in order.
    unfinished : tuple of str
        Tasks nobody could take.
    rounds : int
        Auction rounds run.
    return_m : float
        Total path length of the flights home after the last task [m].
    """

    distance_m: float
    makespan_s: float
    agent_distance_m: dict[str, float]
    done: dict[str, tuple[str, ...]]
    unfinished: tuple[str, ...]
    rounds: int
    return_m: float = 0.0


def playout(
    agents: Sequence[AgentState],
    tasks: Sequence[TaskState],
    policy: AllocationPolicy,
    oracle: CostOracle,
) -> PlayoutResult:
    """Play ``policy`` out from the agents' positions until no task can be started."""
    state = {a.name: replace(a, executing=None, queue=()) for a in agents}
    pending = {t.id: t for t in tasks}
    busy_until: dict[str, float] = {}
    flown = dict.fromkeys(state, 0.0)
    done: dict[str, list[str]] = {name: [] for name in state}
    finished_at = dict.fromkeys(state, 0.0)
    now = 0.0
    rounds = 0
    while pending or busy_until:
        open_tasks = [t for t in tasks if t.id in pending or t.id in _running(state)]
        bidders = [
            replace(a, busy_s=busy_until[a.name] - now) if a.name in busy_until else a
            for a in state.values()
        ]
        result = run_round(bidders, open_tasks, policy, oracle)
        rounds += 1
        for name, queue in result.awards.items():
            agent = state[name]
            if agent.executing is not None or not queue:
                state[name] = replace(agent, queue=queue)
                continue
            task = pending.pop(queue[0])
            leg = oracle.agent_to_task(agent, task)
            flown[name] += leg
            busy_until[name] = now + leg / agent.speed_mps + task.dwell_s
            state[name] = replace(agent, queue=queue, executing=task.id)
        if not busy_until:
            break
        now = min(busy_until.values())
        for name in sorted(n for n, t in busy_until.items() if t <= now):
            del busy_until[name]
            agent = state[name]
            assert agent.executing is not None
            finished = next(t for t in tasks if t.id == agent.executing)
            done[name].append(finished.id)
            finished_at[name] = now
            state[name] = replace(
                agent, position_m=finished.location_m, executing=None, queue=agent.queue[1:]
            )
    end = dict.fromkeys(state, 0.0)
    back_m = 0.0
    for name, agent in state.items():
        if not done[name]:
            continue
        end[name] = finished_at[name]
        if agent.home_m is not None:
            last = next(t for t in tasks if t.id == done[name][-1])
            back = oracle.task_to_task(last, TaskState(f"{name} home", agent.home_m))
            if back < float("inf"):
                back_m += back
                end[name] += back / agent.speed_mps
    return PlayoutResult(
        distance_m=sum(flown.values()),
        makespan_s=max(end.values(), default=0.0),
        agent_distance_m=flown,
        done={k: tuple(v) for k, v in done.items()},
        unfinished=tuple(sorted(pending)),
        rounds=rounds,
        return_m=back_m,
    )


def _running(state: dict[str, AgentState]) -> set[str]:
    return {a.executing for a in state.values() if a.executing is not None}
