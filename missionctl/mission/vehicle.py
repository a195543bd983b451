"""The one interface every vehicle backend implements (``vehicles/sim`` and ``vehicles/px4``).

It belongs to the mission, which drives vehicles through it: the backends, above the mission in
the layers, implement it.

The mission's agent binds a capability library's primitives to these methods, so the same
coordinator and agent code drive a simulated vehicle on a virtual clock and a PX4 autopilot over
MAVLink. All positions are ENU world metres, z up; a backend converts to its own frame inside.

Commands are non-blocking: each call returns :class:`~missionctl.outcome.Outcome`. The first
call starts the command, later calls report progress (RUNNING) until it is done (SUCCESS) or
refused (FAILURE). Calling a command that is already done returns SUCCESS again.

As py_trees' ``Behaviour`` does, the base class gives every optional capability a default
(``advance``, ``busy``, ``fail``, ``odometer_m``, ``battery_fraction``), so the agent and the
mission loop call them on any backend and never probe for them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

from missionctl.outcome import Outcome
from missionctl.spec.model import Vec3

__all__ = ["VehicleBackend"]


class VehicleBackend(ABC):
    """A vehicle as the agent sees it."""

    name: str

    # -- sensed state ------------------------------------------------------------------------
    @abstractmethod
    def position_m(self) -> Vec3:
        """Current position, ENU world frame."""

    @abstractmethod
    def home_m(self) -> Vec3 | None:
        """The home position once set, else None."""

    @abstractmethod
    def is_armed(self) -> bool: ...

    @abstractmethod
    def in_offboard(self) -> bool: ...

    @abstractmethod
    def is_flying(self) -> bool: ...

    @abstractmethod
    def is_landed(self) -> bool:
        """On the ground (landed state), armed or not."""

    def restore_state(
        self,
        *,
        position_m: Vec3,
        home_m: Vec3 | None,
        flying: bool,
        armed: bool,
        offboard: bool,
    ) -> None:
        """Take the state journaled before the mission process died (``serve --resume``).

        A real vehicle is where it is and keeps its own state, so the default does nothing; the
        simulator, whose vehicles died with the process, puts them back where they were.
        """
        return None

    def fault(self) -> str | None:
        """A reason when the vehicle left our control unasked (failsafe, RC override), else None."""
        return None

    @property
    @abstractmethod
    def arrival_tolerance_m(self) -> float:
        """How close to a point counts as being at it [m] (the agent's "at" conditions).

        At least the tolerance within which :meth:`goto` reports SUCCESS, so that a goto that
        succeeded is always "at" its target.
        """

    def busy(self) -> bool | None:
        """Whether a command is still moving the vehicle; None when the backend cannot tell.

        A backend that can tell (the simulator) lets the agent skip ticks that would change
        nothing; the default, None, has every tick run.
        """
        return None

    def odometer_m(self) -> float | None:
        """Distance flown so far [m], if the backend measures it (else the loop integrates)."""
        return None

    def battery_fraction(self) -> float | None:
        """Remaining charge in [0, 1], or None when the vehicle does not report it."""
        return None

    # -- simulation ----------------------------------------------------------------------------
    def advance(self, dt_s: float) -> None:
        """Integrate ``dt_s`` seconds of mission time; a real vehicle moves by itself (no-op)."""
        return None

    def fail(self) -> None:
        """A scripted failure: stop dead. A real vehicle is left to its autopilot (no-op)."""
        return None

    # -- commands (non-blocking) ---------------------------------------------------------------
    @abstractmethod
    def set_home(self) -> Outcome:
        """Record the current position as home."""

    @abstractmethod
    def arm(self) -> Outcome: ...

    @abstractmethod
    def set_offboard(self) -> Outcome: ...

    @abstractmethod
    def takeoff(self, height_m: float) -> Outcome:
        """Climb ``height_m`` above the current position."""

    @abstractmethod
    def goto(self, target_m: Vec3) -> Outcome:
        """Fly straight to ``target_m``; SUCCESS once there (within tolerance, nearly still)."""

    @abstractmethod
    def hold(self) -> None:
        """Hover where it is (also what a vehicle does during a dwell)."""

    @abstractmethod
    def land(self) -> Outcome:
        """Descend and land where it is; SUCCESS once on the ground (and disarmed on PX4)."""
