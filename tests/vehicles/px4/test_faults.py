"""Dispatcher under injected faults: packet loss, lost and duplicated ACKs, refusals, an
unrequested mode change, link loss and a reboot (loopback emulator)."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from missionctl.emulator import FaultPlan, VehicleFaults
from missionctl.errors import DispatchError
from missionctl.mavlink import MavCmd, MsgId, Px4Mode
from missionctl.outcome import Outcome
from missionctl.vehicles.px4.commands import CommandState
from tests.vehicles.px4.rig import Rig


def test_a_flight_with_5_percent_packet_loss_both_ways(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(FaultPlan(all=VehicleFaults(loss_in=0.05, loss_out=0.05), seed=11))
    v = rig.vehicle
    rig.fly_up(1.5)
    for wp in [(13.0, 20.0, 2.5), (13.0, 22.0, 2.5)]:
        assert rig.drive(lambda wp=wp: v.goto(wp)) is Outcome.SUCCESS
    assert rig.drive(v.land) is Outcome.SUCCESS
    assert v.fault() is None
    assert rig.server.packets_in > 0


def test_lost_acks_are_retried_with_confirmation_incremented(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(FaultPlan(all=VehicleFaults(ack_lost=2)))
    v = rig.vehicle
    # A command whose only answer is its ACK: the first two are lost, the third arrives.
    cmd = v.commands.send(MavCmd.REQUEST_MESSAGE, MsgId.AUTOPILOT_VERSION)
    settled = rig.drive(
        lambda: Outcome.RUNNING if cmd.state is CommandState.PENDING else Outcome.SUCCESS
    )
    assert settled is Outcome.SUCCESS and cmd.state is CommandState.ACCEPTED
    sent = [c for command, c in rig.server.commands_seen if command == MavCmd.REQUEST_MESSAGE]
    assert sent == [0, 1, 2]
    # Arming is confirmed by the heartbeat's armed bit even when its ACK is lost.
    assert rig.drive(v.arm) is Outcome.SUCCESS


def test_duplicated_acks_are_harmless(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(FaultPlan(all=VehicleFaults(ack_duplicate=True)))
    rig.fly_up(1.0)
    assert rig.drive(rig.vehicle.land) is Outcome.SUCCESS


def test_temporarily_rejected_is_a_refusal(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(
        FaultPlan(all=VehicleFaults(reject_first=1, reject_commands=(MavCmd.DO_SET_MODE,)))
    )
    v = rig.vehicle
    assert rig.drive(v.set_offboard) is Outcome.FAILURE
    assert v.last_note("set_offboard").startswith("DO_SET_MODE OFFBOARD: TEMPORARILY_REJECTED")
    modes = [c for cmd, c in rig.server.commands_seen if cmd == MavCmd.DO_SET_MODE]
    assert modes == [0]  # refused, not retried
    assert rig.drive(v.set_offboard) is Outcome.SUCCESS  # the tree may try again


def test_an_unrequested_mode_change_mid_task_is_a_fault(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    rig.fly_up(1.5)
    assert v.goto((20.0, 20.0, 2.5)) is Outcome.RUNNING
    assert rig.until(lambda: v.position_m()[0] > 12.0)  # on its way
    rig.server.call(lambda m: m.inject_mode(Px4Mode.POSCTL))  # the pilot flips the RC switch
    assert rig.drive(lambda: v.goto((20.0, 20.0, 2.5)), limit_s=5.0) is Outcome.FAILURE
    reason = v.fault()
    assert reason == (
        "uav1 (system 1): PX4 left OFFBOARD unasked (now POSCTL: failsafe or RC override); "
        "not switching back"
    )
    seen = len(rig.server.commands_seen)
    assert v.set_offboard() is Outcome.FAILURE
    rig.pass_time(2.0)
    assert len(rig.server.commands_seen) == seen  # no DO_SET_MODE was sent
    assert rig.model(lambda m: m.mode) is Px4Mode.POSCTL
    assert rig.drive(v.land) is Outcome.SUCCESS  # an explicit land still works


def test_a_scripted_mode_change_after_takeoff(make_rig: Callable[..., Rig]) -> None:
    faults = VehicleFaults(mode_change_after_takeoff_s=2.0, mode_change_to=Px4Mode.AUTO_LOITER)
    rig = make_rig(FaultPlan(all=faults))
    rig.fly_up(1.5)
    assert rig.until(lambda: rig.vehicle.fault() is not None)
    assert "now AUTO_LOITER" in str(rig.vehicle.fault())


def test_link_loss_is_a_fault_and_px4_fails_safe(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    rig.fly_up(1.5)
    now = rig.server.call(lambda m: m.now_s) - rig.server._started_s
    rig.server.set_faults(VehicleFaults(link_loss_s=(now, None)))
    assert rig.until(lambda: v.fault() is not None)
    assert str(v.fault()).startswith("uav1 (system 1): link lost: no HEARTBEAT for ")
    # PX4 lost the setpoints too. Without GPS it cannot hold or return: it lands at once.
    assert rig.until(lambda: rig.model(lambda m: m.mode) is Px4Mode.AUTO_LAND)
    assert v.goto((12.0, 20.0, 2.5)) is Outcome.FAILURE


def test_a_reboot_is_a_fault(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    assert rig.drive(v.set_home) is Outcome.SUCCESS
    rig.server.reboot()
    assert rig.until(lambda: v.fault() is not None)
    assert rig.server.reboots == 1
    assert v.fault() == "uav1 (system 1): the autopilot rebooted"
    assert v.arm() is Outcome.FAILURE


def test_a_collision_is_reported(make_rig: Callable[..., Rig]) -> None:
    class Rock:
        def is_free(self, p: tuple[float, float, float]) -> bool:
            return p[0] < 12.0  # a wall 2 m east of the origin

    rig = make_rig(map=Rock())
    v = rig.vehicle
    rig.fly_up(1.0)
    rig.drive(lambda: v.goto((15.0, 20.0, 2.0)), limit_s=8.0)
    assert "collision" in str(v.fault()).lower()
    assert v.position_m()[0] < 12.1


def test_signed_link(make_rig: Callable[..., Rig]) -> None:
    key = bytes(range(32))
    rig = make_rig(signing_key=key)
    assert rig.drive(rig.vehicle.arm) is Outcome.SUCCESS
    assert math.isfinite(rig.vehicle.position_m()[0])


def test_a_wrong_signing_key_hears_nothing(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(signing_key=bytes(range(32)), client_key=bytes(32), connect=False)
    with pytest.raises(DispatchError, match=r"no HEARTBEAT from a PX4 with system id 1$"):
        rig.vehicle.wait_ready(2.0)
    rig.vehicle.commands.send(MavCmd.COMPONENT_ARM_DISARM, 1.0)
    rig.pass_time(1.0)
    # Not even sent: a udpin link answers nobody before a validly signed heartbeat.
    assert rig.server.packets_in == 0
    assert list(rig.server.commands_seen) == []


def test_a_flight_with_delay_both_ways(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig(FaultPlan(all=VehicleFaults(delay_in_s=0.15, delay_out_s=0.15)))
    v = rig.vehicle
    rig.fly_up(1.0)
    assert rig.drive(lambda: v.goto((12.0, 21.0, 2.0))) is Outcome.SUCCESS
    assert rig.drive(v.land) is Outcome.SUCCESS
    assert v.fault() is None


def test_a_heartbeat_that_stops_is_link_loss(make_rig: Callable[..., Rig]) -> None:
    rig = make_rig()
    v = rig.vehicle
    now = rig.server.call(lambda m: m.now_s) - rig.server._started_s
    rig.server.set_faults(VehicleFaults(heartbeat_stop_at_s=now))
    assert rig.until(lambda: v.fault() is not None)
    assert str(v.fault()).startswith("uav1 (system 1): link lost: no HEARTBEAT for ")
    with rig.vehicle.link.lock:
        assert v.link.state.position is not None  # positions still flow; the heartbeat decides


def test_leaving_offboard_is_noticed_when_set_offboard_is_not_polled(
    make_rig: Callable[..., Rig],
) -> None:
    # A behaviour tree calls set_offboard until "In OFFBOARD mode" holds, then never again.
    rig = make_rig()
    v = rig.vehicle
    assert rig.drive(v.arm) is Outcome.SUCCESS
    rig.drive(lambda: Outcome.SUCCESS if v.in_offboard() else v.set_offboard())
    assert rig.drive(lambda: v.takeoff(1.0)) is Outcome.SUCCESS
    rig.server.call(lambda m: m.inject_mode(Px4Mode.AUTO_RTL))
    assert rig.until(lambda: v.fault() is not None)
    assert "PX4 left OFFBOARD unasked (now AUTO_RTL" in str(v.fault())
