"""The vehicle interface: the arrival tolerance is required, every other extra has a default."""

from __future__ import annotations

import pytest

from missionctl.mission.vehicle import VehicleBackend
from missionctl.outcome import Outcome
from missionctl.spec.model import Vec3
from missionctl.vehicles.px4.backend import AT_POINT_TOLERANCE_M, Px4Tuning, Px4Vehicle
from missionctl.vehicles.sim import SimVehicle


class _Minimal(VehicleBackend):
    """Only what every backend must say; no arrival tolerance."""

    name = "minimal"

    def position_m(self) -> Vec3:
        return (0.0, 0.0, 0.0)

    def home_m(self) -> Vec3 | None:
        return None

    def is_armed(self) -> bool:
        return False

    def in_offboard(self) -> bool:
        return False

    def is_flying(self) -> bool:
        return False

    def is_landed(self) -> bool:
        return True

    def set_home(self) -> Outcome:
        return Outcome.SUCCESS

    def arm(self) -> Outcome:
        return Outcome.SUCCESS

    def set_offboard(self) -> Outcome:
        return Outcome.SUCCESS

    def takeoff(self, height_m: float) -> Outcome:
        return Outcome.FAILURE

    def goto(self, target_m: Vec3) -> Outcome:
        return Outcome.FAILURE

    def hold(self) -> None:
        return None

    def land(self) -> Outcome:
        return Outcome.SUCCESS


class _WithTolerance(_Minimal):
    arrival_tolerance_m = 0.4


def test_a_backend_without_an_arrival_tolerance_cannot_be_made() -> None:
    # It used to get 0.25 m silently from a getattr fallback in the agent.
    with pytest.raises(TypeError, match="arrival_tolerance_m"):
        _Minimal()  # type: ignore[abstract]


def test_every_optional_capability_has_a_default() -> None:
    v = _WithTolerance()
    v.advance(0.2)
    v.fail()
    assert (v.busy(), v.odometer_m(), v.battery_fraction(), v.fault()) == (None, None, None, None)


def test_the_backends_say_their_tolerance() -> None:
    assert "arrival_tolerance_m" not in Px4Vehicle.__abstractmethods__
    # The agent's "at a point" is no tighter than the dispatcher's own arrival check.
    assert Px4Tuning().arrival_tolerance_m <= AT_POINT_TOLERANCE_M
    assert SimVehicle.arrival_tolerance_m < 0.01
