"""The dispatcher on a GPS-denied PX4 (the emulator's default profile): ready without
HOME_POSITION, home where it arms, arming in OFFBOARD, and the failsafe parameters read at
connect and named when they would climb or need GPS underground."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterator

import pytest

from missionctl.emulator import EmulatorFleet, free_udp_ports, start_for_mission
from missionctl.emulator.params import MINE_PARAMS, Px4Params
from missionctl.errors import DispatchError
from missionctl.mavlink import MavCmd
from missionctl.outcome import Outcome
from missionctl.spec import Mission, load_mission
from missionctl.vehicles.px4 import connect_fleet
from tests.conftest import FIELD_DEMO
from tests.vehicles.px4.rig import ORIGIN, Rig, rehearsal_clock


def test_ready_without_home_position_and_home_is_where_it_arms(
    make_rig: Callable[..., Rig],
) -> None:
    rig = make_rig()  # gps-denied: PX4 never sends HOME_POSITION
    v = rig.vehicle
    assert v.ready() is None
    with v.link.lock:
        assert v.link.state.home_ned_m is None
    assert rig.drive(v.set_home) is Outcome.SUCCESS
    home = v.home_m()
    assert home is not None and math.dist(home, ORIGIN) < 0.1
    rig.fly_up(1.0)
    away = (ORIGIN[0] + 3.0, ORIGIN[1] + 1.0, ORIGIN[2] + 1.0)
    assert rig.drive(lambda: v.goto(away)) is Outcome.SUCCESS
    assert rig.drive(v.land) is Outcome.SUCCESS
    assert rig.drive(v.arm) is Outcome.SUCCESS  # a second flight from here
    home = v.home_m()
    assert home is not None and math.dist(home[:2], away[:2]) < 0.3


def test_arming_switches_to_offboard_first(make_rig: Callable[..., Rig]) -> None:
    # PX4 refuses to arm in Hold without a global position ("No valid global position").
    rig = make_rig()
    v = rig.vehicle
    assert rig.drive(v.arm) is Outcome.SUCCESS
    assert v.is_armed() and v.in_offboard() and v.is_landed()
    commands = [c for c, _ in rig.server.commands_seen]
    assert commands.index(MavCmd.DO_SET_MODE) < commands.index(MavCmd.COMPONENT_ARM_DISARM)
    assert math.dist(v.position_m(), ORIGIN) < 0.1  # OFFBOARD on the ground holds it there


def _one_agent() -> Mission:
    mission = load_mission(FIELD_DEMO)
    (port,) = free_udp_ports(1)
    agent = dataclasses.replace(mission.agents[0], link=f"udpin:127.0.0.1:{port}")
    return dataclasses.replace(mission, agents=(agent,))


@pytest.fixture
def emulated() -> Iterator[Callable[[Px4Params], tuple[Mission, EmulatorFleet]]]:
    started: list[EmulatorFleet] = []

    def start(params: Px4Params) -> tuple[Mission, EmulatorFleet]:
        mission = _one_agent()
        fleet = start_for_mission(mission, clock=rehearsal_clock(), params=params)
        started.append(fleet)
        return mission, fleet

    yield start
    for fleet in started:
        fleet.stop()


def test_px4s_default_failsafes_are_refused_by_name(
    emulated: Callable[[Px4Params], tuple[Mission, EmulatorFleet]],
) -> None:
    mission, fleet = emulated(Px4Params())  # PX4's defaults: made for open sky
    warnings: list[str] = []
    with pytest.raises(DispatchError) as err:
        connect_fleet(mission, clock=fleet.clock, ready_timeout_s=20, on_warning=warnings.append)
    finding = (
        "uav1 (system 1): COM_OBL_RC_ACT = 0: Position needs RC; without it PX4 falls back to "
        "Return, which climbs to RTL_RETURN_ALT and needs a global position (GPS)"
    )
    assert warnings == [finding]
    assert str(err.value) == (
        "refusing to fly: underground, the vehicle's own failsafe would climb or need GPS: "
        f"{finding}. Set COM_OBL_RC_ACT to 4 (Land) and NAV_DLL_ACT to 0 (off) or 3 (Land), "
        "or accept the risk with --accept-failsafe"
    )


def test_accepted_failsafes_fly_with_warnings_and_safe_ones_are_quiet(
    emulated: Callable[[Px4Params], tuple[Mission, EmulatorFleet]],
) -> None:
    risky = dataclasses.replace(
        MINE_PARAMS,
        nav_dll_act=2,
        com_of_loss_t_s=0.2,  # type: ignore[arg-type]
    )
    mission, fleet = emulated(risky)
    warnings: list[str] = []
    with connect_fleet(
        mission,
        clock=fleet.clock,
        ready_timeout_s=20,
        on_warning=warnings.append,
        accept_failsafe=True,
    ) as vehicles:
        assert vehicles["uav1"].params.values["NAV_DLL_ACT"] == 2
    assert warnings == [
        "uav1 (system 1): COM_OF_LOSS_T = 0.2: a setpoint gap this short ends OFFBOARD",
        "uav1 (system 1): NAV_DLL_ACT = 2: Return climbs to RTL_RETURN_ALT and needs a global "
        "position (GPS)",
    ]
    mission, fleet = emulated(MINE_PARAMS)
    quiet: list[str] = []
    with connect_fleet(mission, clock=fleet.clock, ready_timeout_s=20, on_warning=quiet.append):
        pass
    assert quiet == []
