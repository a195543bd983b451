"""The policy interface and the registry that turns ``auction.policy`` into a policy object.

A policy sees one round's :class:`RoundProblem` (bidders, announced tasks, bids) and returns each
agent's ordered queue of announced tasks. Everything a round does before and after that (which
tasks are announced, how bids are made, what kept tasks do) lives once in
:mod:`missionctl.allocation.round`.

The registry is the one list of policy names. A policy class registers itself with
:func:`register_policy`; the built-in ones are imported by the package (``missionctl.allocation``),
never from here, so this module imports none of its plugins. The CLI's ``--policy`` choices and
help come from :func:`policy_names` and :func:`policy_summaries`; the mission schema's
``auction.policy`` enum and description are a static file, which a test keeps equal to the
built-in entries.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from missionctl.allocation.oracle import CostOracle, task_length_matrix
from missionctl.allocation.state import AgentState, TaskState
from missionctl.errors import AllocationError
from missionctl.spec.model import AuctionSettings

if TYPE_CHECKING:
    from numpy.typing import NDArray

__all__ = [
    "Allocation",
    "AllocationPolicy",
    "RoundProblem",
    "make_policy",
    "policy_names",
    "policy_schema",
    "policy_summaries",
    "register_policy",
    "registered_policies",
    "unregister_policy",
]


@dataclass(frozen=True)
class RoundProblem:
    """One round as a policy sees it.

    Attributes
    ----------
    agents : tuple of AgentState
        The bidders (alive, in contact), in the coordinator's order.
    tasks : tuple of TaskState
        The announced tasks, in the coordinator's order.
    lengths_m : array (n_agents, n_tasks)
        Path lengths [m]; ``inf`` where the agent may not or cannot bid.
    bids : array (n_agents, n_tasks)
        ``lengths_m * scale[:, None]``, in bid units (metres or seconds, times ``cost_scale``).
    scale : array (n_agents,)
        Bid units per metre for each agent: ``cost_scale`` (``bid: distance``) or
        ``cost_scale / speed_mps`` (``bid: time``).
    kept : mapping of agent name to TaskState
        Tasks in execution that stay with their agent this round (not announced).
    oracle : CostOracle
        For task-to-task lengths (queue policies).
    settings : AuctionSettings
        The auction settings the policy was made from.
    """

    agents: tuple[AgentState, ...]
    tasks: tuple[TaskState, ...]
    lengths_m: NDArray[np.float64]
    bids: NDArray[np.float64]
    scale: NDArray[np.float64]
    kept: Mapping[str, TaskState]
    oracle: CostOracle
    settings: AuctionSettings = field(default_factory=AuctionSettings)

    def task_lengths(self) -> tuple[tuple[TaskState, ...], NDArray[np.float64]]:
        """Announced tasks followed by kept ones, and their task-to-task lengths [m]."""
        every = self.tasks + tuple(t for t in self.kept.values() if t not in self.tasks)
        return every, task_length_matrix(self.oracle, every)


@dataclass(frozen=True)
class Allocation:
    """A policy's answer: each agent's ordered queue of announced task ids, and its objective.

    ``objective`` names what the policy optimized (``profit``, ``cost``, ``distance`` or
    ``makespan``) and ``value`` is its value for this round.
    """

    queues: Mapping[str, tuple[str, ...]]
    objective: str
    value: float


class AllocationPolicy(ABC):
    """Bids to awards. Subclasses register under a name with :func:`register_policy`."""

    #: The ``auction.policy`` name.
    name: ClassVar[str] = ""
    #: One line for the CLI help and the schema's description of ``auction.policy``.
    summary: ClassVar[str] = ""
    #: True if an agent may hold several tasks (bundle, tour); False for one-step policies, whose
    #: agents with a kept task do not bid.
    plans_queues: ClassVar[bool] = False
    #: False if the same round can give different awards on another run (a wall-clock budget).
    deterministic: ClassVar[bool] = True

    def __init__(self, settings: AuctionSettings) -> None:
        self.settings = settings

    def bids_wanted(self, n_bidders: int, n_tasks: int) -> int:
        """How many bids each agent need make in a mission of ``n_tasks`` tasks, its cheapest
        (0: one on every task).

        A mission asks its agents for no more (``Announce.best``): the rest cannot change the
        awards, and bidding on all of a 10,000-task pool every round makes a mission quadratic.
        """
        return 0

    def bid_mask(
        self, agents: Sequence[AgentState], tasks: Sequence[TaskState]
    ) -> NDArray[np.bool_] | None:
        """Which pairs to ask the oracle for (None: all). Local bidding narrows it."""
        return None

    def filter_bids(self, lengths_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Drop pairs after the lengths are known (local bidding by path distance)."""
        return lengths_m

    @abstractmethod
    def allocate(self, problem: RoundProblem) -> Allocation:
        """Each agent's queue of announced tasks for this round."""


_REGISTRY: dict[str, type[AllocationPolicy]] = {}


def register_policy(cls: type[AllocationPolicy]) -> type[AllocationPolicy]:
    """Class decorator: make ``cls`` available to :func:`make_policy` under ``cls.name``.

    Raises
    ------
    AllocationError
        If the name is empty or taken, or the class has no ``summary``.

    Examples
    --------
    >>> @register_policy
    ... class Idle(AllocationPolicy):
    ...     name = "idle_example"
    ...     summary = "nobody gets anything"
    ...     def allocate(self, problem):
    ...         return Allocation({a.name: () for a in problem.agents}, "cost", 0.0)
    >>> "idle_example" in policy_names()
    True
    >>> unregister_policy("idle_example")
    """
    if not cls.name or cls.name in _REGISTRY:
        raise AllocationError(f"policy name {cls.name!r} is empty or already registered")
    if not cls.summary:
        raise AllocationError(f"policy {cls.name!r} has no summary (its one line of help)")
    _REGISTRY[cls.name] = cls
    return cls


def unregister_policy(name: str) -> None:
    """Remove a registered policy (a test's own policy, once the test is done)."""
    if _REGISTRY.pop(name, None) is None:
        raise AllocationError(f"policy {name!r} is not registered")


def policy_names() -> tuple[str, ...]:
    """The registered policy names, sorted."""
    return tuple(sorted(_REGISTRY))


def policy_summaries() -> dict[str, str]:
    """Each registered policy's one line of help, by name (sorted)."""
    return {name: _REGISTRY[name].summary for name in policy_names()}


def registered_policies() -> dict[str, type[AllocationPolicy]]:
    """A copy of the registry: name to policy class."""
    return dict(_REGISTRY)


def policy_schema() -> dict[str, object]:
    """The ``auction.policy`` property of schemas/mission.schema.json, from the registry.

    The schema is a static file shipped in the wheel, so it cannot be generated at run time; a
    test compares this with it (and prints this to paste when they differ).
    """
    lines = "; ".join(f"{name}: {summary}" for name, summary in policy_summaries().items())
    return {
        "enum": list(policy_names()),
        "default": AuctionSettings.policy,
        "description": f"The allocation policy. {lines}.",
    }


def make_policy(settings: AuctionSettings) -> AllocationPolicy:
    """The policy named by ``settings.policy``, configured by the rest of ``settings``.

    Raises
    ------
    AllocationError
        For an unknown name or settings the policy cannot work with.
    """
    try:
        factory = _REGISTRY[settings.policy]
    except KeyError:
        raise AllocationError(
            f"auction.policy: unknown policy {settings.policy!r}; "
            f"expected one of {', '.join(policy_names())}"
        ) from None
    return factory(settings)
