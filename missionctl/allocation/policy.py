"""The policy interface and the registry that turns ``auction.policy`` into a policy object.

A policy sees one round's :class:`RoundProblem` (bidders, announced tasks, bids) and returns each
agent's ordered queue of announced tasks. Everything a round does before and after that (which
tasks are announced, how bids are made, what kept tasks do) lives once in
:mod:`missionctl.allocation.round`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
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
    "register_policy",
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
    #: True if an agent may hold several tasks (bundle, tour); False for one-step policies, whose
    #: agents with a kept task do not bid.
    plans_queues: ClassVar[bool] = False

    def __init__(self, settings: AuctionSettings) -> None:
        self.settings = settings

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


_REGISTRY: dict[str, Callable[[AuctionSettings], AllocationPolicy]] = {}


def register_policy(
    cls: type[AllocationPolicy],
) -> type[AllocationPolicy]:
    """Class decorator: make ``cls`` available to :func:`make_policy` under ``cls.name``."""
    if not cls.name or cls.name in _REGISTRY:
        raise AllocationError(f"policy name {cls.name!r} is empty or already registered")
    _REGISTRY[cls.name] = cls
    return cls


def policy_names() -> tuple[str, ...]:
    """The registered policy names."""
    _load_builtin()
    return tuple(sorted(_REGISTRY))


def make_policy(settings: AuctionSettings) -> AllocationPolicy:
    """The policy named by ``settings.policy``, configured by the rest of ``settings``.

    Raises
    ------
    AllocationError
        For an unknown name or settings the policy cannot work with (for example ``local`` with
        neither ``radius_m`` nor ``k_nearest``).
    """
    _load_builtin()
    try:
        factory = _REGISTRY[settings.policy]
    except KeyError:
        raise AllocationError(
            f"auction.policy: unknown policy {settings.policy!r}; "
            f"expected one of {', '.join(sorted(_REGISTRY))}"
        ) from None
    return factory(settings)


def _load_builtin() -> None:
    # The built-in policies register themselves on import; imported here, not at the top, because
    # they import this module.
    from missionctl.allocation import baselines, bundle, local, reactive  # noqa: F401
