"""The dry-run vehicle: kinematic motion on a virtual clock, checked against the map.

Commands follow :class:`~missionctl.vehicles.base.VehicleBackend`: they only set a goal and return
RUNNING; :meth:`SimVehicle.advance` integrates the motion over ``dt_s`` seconds of mission time.
Every segment flown is checked against the voxel map, so a bug that would fly an agent into rock
raises :class:`~missionctl.errors.MissionError` instead of producing a plausible-looking report.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np

from missionctl.errors import MissionError
from missionctl.outcome import Outcome
from missionctl.spec.model import Vec3
from missionctl.vehicles.base import VehicleBackend
from missionctl.vehicles.sim.occupancy import (
    OccupancyGrid,
    first_above_ceiling,
    first_blocked,
    points_blocked,
)

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap

__all__ = ["SimVehicle"]

#: Arrival tolerance [m]; the simulator lands exactly on targets, this only absorbs float error.
_EPS_M = 1e-6


@dataclass
class _Command:
    kind: str  # "climb" | "goto" | "land"
    target_m: np.ndarray
    done: bool = False


def _close(a: np.ndarray, b: Vec3) -> bool:
    """``numpy.allclose(a, b)`` (rtol 1e-5, atol 1e-8) for three components, without its cost:
    the agent asks every step whether its goto still targets the same point."""
    return all(abs(float(x) - y) <= 1e-8 + 1e-5 * abs(y) for x, y in zip(a, b, strict=True))


def _vec(p: np.ndarray) -> Vec3:
    return (float(p[0]), float(p[1]), float(p[2]))


class SimVehicle(VehicleBackend):
    """A point-mass quadrotor that flies straight lines at constant speed.

    It arrives exactly on its targets, so its ``arrival_tolerance_m`` is tiny: an agent's "at
    goal point" then turns true only when a command completes, never mid-step.

    Parameters
    ----------
    name:
        The agent's name (used in error messages).
    start_m:
        Start position on the ground, ENU [m]. Must be in free space.
    grid:
        The voxel map (``VoxelMap``); positions are checked against its occupied voxels.
    speed_mps:
        Horizontal/3D cruise speed of ``goto`` [m/s].
    vertical_speed_mps:
        Climb and descent speed of ``takeoff`` and ``land`` [m/s].
    ceiling_m:
        Flight ceiling [m above the floor] (:mod:`missionctl.maps.ceiling`; needs a
        ``VoxelMap`` as ``grid``). A command that would cross it raises ``MissionError``, as
        flying into rock does. None: no ceiling.
    """

    #: How close to a target counts as arrived [m] (the agent's "at" conditions use it).
    arrival_tolerance_m = 1e-3

    def __init__(
        self,
        name: str,
        *,
        start_m: Vec3,
        grid: OccupancyGrid,
        speed_mps: float,
        vertical_speed_mps: float = 1.0,
        ceiling_m: float | None = None,
    ) -> None:
        self.name = name
        self._grid = grid
        self._ceiling_m = ceiling_m
        self._speed_mps = float(speed_mps)
        self._vspeed_mps = float(vertical_speed_mps)
        self._pos = np.asarray(start_m, dtype=float)
        self._pos_t: Vec3 | None = None
        if bool(points_blocked(grid, self._pos)[0]):
            raise MissionError(
                f"agent '{name}': start position {_fmt(self._pos)} is in rock or outside the map"
            )
        self._ground_z = float(self._pos[2])
        self._home: np.ndarray | None = None
        self._armed = False
        self._offboard = False
        self._flying = False
        self._failed = False
        self._cmd: _Command | None = None
        self.distance_m = 0.0
        """Distance flown so far [m]."""

    # -- sensed state ----------------------------------------------------------------------
    def position_m(self) -> Vec3:
        # Read many times a step (tree conditions, heartbeat, tracker): converted once a move.
        if self._pos_t is None:
            self._pos_t = _vec(self._pos)
        return self._pos_t

    def home_m(self) -> Vec3 | None:
        return None if self._home is None else _vec(self._home)

    def is_armed(self) -> bool:
        return self._armed

    def in_offboard(self) -> bool:
        return self._offboard

    def is_flying(self) -> bool:
        return self._flying

    def is_landed(self) -> bool:
        return not self._flying and (self._cmd is None or self._cmd.kind != "climb")

    def fault(self) -> str | None:
        return "failed" if self._failed else None

    def restore_state(
        self,
        *,
        position_m: Vec3,
        home_m: Vec3 | None,
        flying: bool,
        armed: bool,
        offboard: bool,
    ) -> None:
        self._pos = np.asarray(position_m, dtype=float)
        self._pos_t = None
        if bool(points_blocked(self._grid, self._pos)[0]):
            raise MissionError(
                f"agent '{self.name}': journaled position {_fmt(self._pos)} is in rock or "
                "outside the map"
            )
        self._home = None if home_m is None else np.asarray(home_m, dtype=float)
        if self._home is not None:
            self._ground_z = float(self._home[2])
        self._flying, self._armed, self._offboard = flying, armed, offboard
        self._cmd = None

    def busy(self) -> bool:
        """True while a command is still moving the vehicle."""
        return self._cmd is not None and not self._cmd.done and not self._failed

    def odometer_m(self) -> float:
        return self.distance_m

    # -- commands ---------------------------------------------------------------------------
    def set_home(self) -> Outcome:
        if self._failed:
            return Outcome.FAILURE
        self._home = self._pos.copy()
        return Outcome.SUCCESS

    def arm(self) -> Outcome:
        if self._failed:
            return Outcome.FAILURE
        self._armed = True
        return Outcome.SUCCESS

    def set_offboard(self) -> Outcome:
        if self._failed:
            return Outcome.FAILURE
        self._offboard = True
        return Outcome.SUCCESS

    def takeoff(self, height_m: float) -> Outcome:
        if self._failed or not (self._armed and self._offboard):
            return Outcome.FAILURE
        if self._flying:
            return Outcome.SUCCESS
        if self._cmd is not None and self._cmd.kind == "climb":
            return self._progress()
        self._ground_z = float(self._pos[2])
        self._start(_Command("climb", self._pos + np.array([0.0, 0.0, float(height_m)])))
        return Outcome.RUNNING

    def goto(self, target_m: Vec3) -> Outcome:
        if self._failed or not self._flying:
            return Outcome.FAILURE
        target = np.asarray(target_m, dtype=float)
        cmd = self._cmd
        if cmd is not None and cmd.kind == "goto" and _close(cmd.target_m, target_m):
            return self._progress()
        if np.linalg.norm(target - self._pos) <= _EPS_M:
            self._cmd = _Command("goto", target, done=True)
            return Outcome.SUCCESS
        self._start(_Command("goto", target))
        return Outcome.RUNNING

    def hold(self) -> None:
        # A hover: drop whatever was moving the vehicle, stay where it is.
        if self._cmd is not None and self._cmd.kind != "land":
            if self._cmd.kind == "climb" and self._pos[2] > self._ground_z + _EPS_M:
                # Held mid-take-off, it hovers off the ground: it is flying (PX4 would say so).
                self._flying = True
            self._cmd = None

    def land(self) -> Outcome:
        if self._failed:
            return Outcome.FAILURE
        if not self._flying:
            return Outcome.SUCCESS
        if self._cmd is not None and self._cmd.kind == "land":
            return self._progress()
        self._start(_Command("land", np.array([self._pos[0], self._pos[1], self._ground_z])))
        return Outcome.RUNNING

    def fail(self) -> None:
        """Stop dead: no more motion, every later command fails (a scripted fault)."""
        self._failed = True
        self._cmd = None

    # -- integration ------------------------------------------------------------------------
    def advance(self, dt_s: float) -> None:
        """Integrate the current command over ``dt_s`` seconds of mission time."""
        cmd = self._cmd
        if self._failed or cmd is None or cmd.done:
            return
        speed = self._speed_mps if cmd.kind == "goto" else self._vspeed_mps
        delta = cmd.target_m - self._pos
        dist = float(np.linalg.norm(delta))
        step = speed * dt_s
        if step >= dist - _EPS_M:
            self.distance_m += dist
            self._pos = cmd.target_m.copy()
            self._pos_t = None
            self._finish(cmd)
        else:
            self.distance_m += step
            self._pos = self._pos + delta * (step / dist)
            self._pos_t = None

    def _start(self, cmd: _Command) -> None:
        # Motion is a straight line to the target, so checking the whole segment once when the
        # command starts is the same as checking every step, and much cheaper.
        hit = first_blocked(self._grid, self._pos, cmd.target_m)
        if hit is not None:
            if cmd.kind != "land":
                point = self._pos + (cmd.target_m - self._pos) * hit[0]
                raise MissionError(
                    f"agent '{self.name}' would enter rock at {_fmt(point)} flying from "
                    f"{_fmt(self._pos)} to {_fmt(cmd.target_m)}"
                )
            # Landing meets the floor before the take-off height: touch down on it.
            cmd.target_m = self._pos + (cmd.target_m - self._pos) * hit[1]
        if cmd.kind != "land" and self._ceiling_m is not None:
            # A ceiling is measured from the floor, which only a VoxelMap knows.
            grid = cast("VoxelMap", self._grid)
            over = first_above_ceiling(grid, self._pos, cmd.target_m, self._ceiling_m)
            if over is not None:
                from missionctl.maps.ceiling import ceiling_words

                point = self._pos + (cmd.target_m - self._pos) * over
                raise MissionError(
                    f"agent '{self.name}' would fly {ceiling_words(grid, point, self._ceiling_m)} "
                    f"at {_fmt(point)} flying from {_fmt(self._pos)} to {_fmt(cmd.target_m)}"
                )
        self._cmd = cmd

    def _progress(self) -> Outcome:
        assert self._cmd is not None
        return Outcome.SUCCESS if self._cmd.done else Outcome.RUNNING

    def _finish(self, cmd: _Command) -> None:
        cmd.done = True
        if cmd.kind == "climb":
            self._flying = True
        elif cmd.kind == "land":
            # PX4 disarms on touchdown; the simulator does the same so that a re-take-off re-arms.
            self._flying = False
            self._armed = False


def _fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(v):.2f}" for v in p) + ")"
