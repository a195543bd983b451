"""The agent's vehicle primitives: what a capability library's actions and conditions bind to.

:class:`AgentPrimitives` binds the reference library's primitive names (see
``capability_libraries/px4_quadrotor.yaml``) to one vehicle and one planner, and fills a
:class:`~missionctl.bt.primitives.PrimitiveRegistry`. The same object drives a ``SimVehicle`` and a
``Px4Vehicle``: it only calls the :class:`~missionctl.vehicles.base.VehicleBackend` interface.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from missionctl.bt.primitives import PrimitiveRegistry
from missionctl.errors import NoPath
from missionctl.mission.vehicle import VehicleBackend
from missionctl.outcome import Outcome
from missionctl.spec.model import Vec3

if TYPE_CHECKING:
    from missionctl.planning import Planner

__all__ = ["ACTION_PRIMITIVES", "CONDITION_PRIMITIVES", "AgentPrimitives", "PathFollower"]

#: The action primitives every agent provides, the dry run's and PX4's alike (one
#: :class:`AgentPrimitives` drives both). A library that names another cannot fly: ``validate``,
#: ``plan`` and ``run`` refuse it at its line (:mod:`missionctl.mission.behaviour`).
ACTION_PRIMITIVES: tuple[str, ...] = (
    "set_home_location",
    "arm",
    "set_flight_mode_offboard",
    "takeoff",
    "update_path",
    "follow_path",
    "return_home",
    "land",
)
#: The condition primitives every agent provides: its vehicle's and its own (``has_task`` and
#: ``idle_timeout_elapsed``, which the root tree asks).
CONDITION_PRIMITIVES: tuple[str, ...] = (
    "has_home_location",
    "is_armed",
    "in_offboard_mode",
    "is_flying",
    "has_path",
    "at_goal_point",
    "at_home",
    "is_landed",
    "has_task",
    "idle_timeout_elapsed",
)


class PathFollower:
    """A planned path being flown waypoint by waypoint with successive ``goto`` commands."""

    def __init__(self, goal_m: Vec3, waypoints_m: tuple[Vec3, ...]) -> None:
        self.goal_m = goal_m
        self.waypoints_m = waypoints_m
        self.index = 0

    def step(self, vehicle: VehicleBackend) -> Outcome:
        """Advance along the path; SUCCESS once the last waypoint is reached."""
        while self.index < len(self.waypoints_m):
            outcome = vehicle.goto(self.waypoints_m[self.index])
            if outcome is not Outcome.SUCCESS:
                return outcome
            # Waypoint reached: command the next one in the same tick, so no time is lost.
            self.index += 1
        return Outcome.SUCCESS


class AgentPrimitives:
    """Primitives of one agent, bound to its vehicle and planner.

    Parameters
    ----------
    vehicle:
        The vehicle backend.
    planner:
        A ``missionctl.planning.Planner`` (``path(start_m, goal_m)`` with ``waypoints_m``).
    goal_m:
        Returns the current task's location, or None when no task is held.
    takeoff_height_m:
        Climb above the take-off point [m].
    tolerance_m:
        How close counts as "at" a point [m].
    """

    def __init__(
        self,
        vehicle: VehicleBackend,
        planner: Planner,
        *,
        goal_m: Callable[[], Vec3 | None],
        home_fallback_m: Vec3,
        takeoff_height_m: float,
        tolerance_m: float,
        is_free: Callable[[Vec3], bool],
    ) -> None:
        self.vehicle = vehicle
        self.planner = planner
        self._goal_m = goal_m
        self._home_fallback_m = home_fallback_m
        self._takeoff_height_m = takeoff_height_m
        self._tol_m = tolerance_m
        self._is_free = is_free
        self._task_path: PathFollower | None = None
        self._home_path: PathFollower | None = None

    # -- helpers ----------------------------------------------------------------------------
    def home_m(self) -> Vec3:
        return self.vehicle.home_m() or self._home_fallback_m

    def home_hover_m(self) -> Vec3:
        """Where the return home flies to: above home at take-off height, if that is free."""
        h = self.home_m()
        above = (h[0], h[1], h[2] + self._takeoff_height_m)
        return above if self._is_free(above) else h

    def _plan(self, goal_m: Vec3) -> PathFollower:
        start = self.vehicle.position_m()
        path = self.planner.path(start, goal_m)
        waypoints: tuple[Vec3, ...] = tuple(
            (float(w[0]), float(w[1]), float(w[2])) for w in path.waypoints_m
        )
        # The planner ends at the goal voxel's centre; finish on the exact point when it is free.
        if not waypoints or (math.dist(waypoints[-1], goal_m) > 1e-6 and self._is_free(goal_m)):
            waypoints = (*waypoints, goal_m)
        return PathFollower(goal_m, waypoints)

    def _near(self, a: Vec3, b: Vec3) -> bool:
        return math.dist(a, b) <= self._tol_m

    # -- actions ----------------------------------------------------------------------------
    def takeoff(self) -> Outcome:
        return self.vehicle.takeoff(self._takeoff_height_m)

    def update_path(self) -> Outcome:
        goal = self._goal_m()
        if goal is None:
            return Outcome.FAILURE
        try:
            self._task_path = self._plan(goal)
        except NoPath:
            return Outcome.FAILURE
        return Outcome.SUCCESS

    def follow_path(self) -> Outcome:
        if not self.has_path():
            return Outcome.FAILURE
        assert self._task_path is not None
        return self._task_path.step(self.vehicle)

    def return_home(self) -> Outcome:
        hover = self.home_hover_m()
        if self._home_path is None or self._home_path.goal_m != hover:
            try:
                self._home_path = self._plan(hover)
            except NoPath:
                return Outcome.FAILURE
        return self._home_path.step(self.vehicle)

    def halt_preempted(self) -> None:
        """Halt of a motion pre-empted by another branch of the tree: forget the path home.

        No hover command here: py_trees halts the old branch *after* the new one has ticked, so
        a hover would cancel the command the new branch just gave. When no branch takes over,
        the agent itself commands the hover.
        """
        self._home_path = None

    def forget_task_path(self) -> None:
        """A task (re)started: plan it from where the vehicle is now, never from an old path."""
        self._task_path = None

    def halt_motion(self) -> None:
        """A pre-empted motion: hover, and forget the path home so that it is replanned."""
        self._home_path = None
        self.vehicle.hold()

    # -- conditions -------------------------------------------------------------------------
    def has_path(self) -> bool:
        goal = self._goal_m()
        return self._task_path is not None and goal is not None and self._task_path.goal_m == goal

    def at_goal_point(self) -> bool:
        goal = self._goal_m()
        return goal is not None and self._near(self.vehicle.position_m(), goal)

    def at_home(self) -> bool:
        p = self.vehicle.position_m()
        h = self.home_m()
        horizontal = math.hypot(p[0] - h[0], p[1] - h[1]) <= self._tol_m
        return (
            horizontal and h[2] - self._tol_m <= p[2] <= h[2] + self._takeoff_height_m + self._tol_m
        )

    def register(self, registry: PrimitiveRegistry) -> None:
        """Bind every primitive this agent provides under its primitive name (the agent adds
        ``has_task`` and ``idle_timeout_elapsed``); :data:`ACTION_PRIMITIVES` and
        :data:`CONDITION_PRIMITIVES` list them, and a test keeps them equal."""
        v = self.vehicle
        registry.register_action("set_home_location", v.set_home)
        registry.register_action("arm", v.arm)
        registry.register_action("set_flight_mode_offboard", v.set_offboard)
        registry.register_action("takeoff", self.takeoff)
        registry.register_action("update_path", self.update_path)
        registry.register_action("follow_path", self.follow_path, self.halt_preempted)
        registry.register_action("return_home", self.return_home, self.halt_preempted)
        registry.register_action("land", v.land)
        registry.register_condition("has_home_location", lambda: v.home_m() is not None)
        registry.register_condition("is_armed", v.is_armed)
        registry.register_condition("in_offboard_mode", v.in_offboard)
        registry.register_condition("is_flying", v.is_flying)
        registry.register_condition("has_path", self.has_path)
        registry.register_condition("at_goal_point", self.at_goal_point)
        registry.register_condition("at_home", self.at_home)
        registry.register_condition("is_landed", v.is_landed)
