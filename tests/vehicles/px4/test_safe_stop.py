"""The safe stop a stopped mission calls (issue 17, item 1): every vehicle holds, then lands where
it is and disarms, within a bound; after a fault too; a second signal abandons the wait."""

from __future__ import annotations

import math
import threading
from collections.abc import Callable

from missionctl.mavlink import Px4Mode
from missionctl.outcome import Outcome
from missionctl.vehicles.px4 import Px4Fleet
from tests.vehicles.px4.rig import ORIGIN, Rig


def test_a_safe_stop_lands_where_the_vehicle_is_and_disarms(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    rig.fly_up(1.5)
    far = (ORIGIN[0] + 8.0, ORIGIN[1], ORIGIN[2] + 1.5)
    assert v.goto(far) is Outcome.RUNNING
    assert rig.until(lambda: v.position_m()[0] > ORIGIN[0] + 2.0)  # mid-leg
    stopped_at = v.position_m()
    result = Px4Fleet({"uav1": v}).land_all(timeout_s=60.0, hold_s=1.0)
    assert result == {"uav1": "landed"}
    assert not v.is_armed() and v.is_landed()
    # Where it stopped (braking from 2 m/s), not at home and not at the goal.
    assert math.dist(v.position_m()[:2], stopped_at[:2]) < 2.5
    assert math.dist(v.position_m()[:2], far[:2]) > 3.0
    assert rig.model(lambda m: m.mode) is Px4Mode.AUTO_LAND


def test_a_safe_stop_after_a_fault_still_lands(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    rig.fly_up(1.5)
    rig.server.call(lambda m: m.inject_mode(Px4Mode.POSCTL))  # someone took over
    assert rig.until(lambda: v.fault() is not None)
    assert Px4Fleet({"uav1": v}).land_all(timeout_s=60.0) == {"uav1": "landed"}


def test_a_second_signal_abandons_the_wait(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    rig.fly_up(1.5)
    abandon = threading.Event()
    abandon.set()
    (result,) = Px4Fleet({"uav1": v}).land_all(timeout_s=60.0, abandon=abandon).values()
    assert result.startswith("not landed (abandoned after 0 s): ")
