"""Each PX4 pitfall: the naive client falls in, the dispatcher does not (loopback emulator)."""

from __future__ import annotations

import math
from collections.abc import Callable

from missionctl.mavlink import MavCmd, MavResult, Px4Mode, custom_mode_word
from missionctl.outcome import Outcome
from tests.vehicles.px4.rig import ORIGIN, NaiveClient, Rig

OFFBOARD_WORD = custom_mode_word(Px4Mode.OFFBOARD)


def test_packed_mode_word(naive_rig: tuple[Rig, NaiveClient], make_rig: Callable[..., Rig]) -> None:
    _, naive = naive_rig
    naive.stream((0.0, 0.0, 0.0), 1.2)
    # The naive client packs the heartbeat word into param2: PX4 says ACCEPTED and does nothing.
    result = naive.command(MavCmd.DO_SET_MODE, 1, float(OFFBOARD_WORD), 0)
    assert result == MavResult.ACCEPTED
    naive.stream((0.0, 0.0, 0.0), 1.5)
    assert naive.heartbeat.custom_mode != OFFBOARD_WORD
    # The dispatcher sends main mode 6 and sub mode 0 in param2/param3, and gets OFFBOARD.
    good = make_rig()
    assert good.drive(good.vehicle.set_offboard) is Outcome.SUCCESS
    assert good.model(lambda m: m.mode) is Px4Mode.OFFBOARD


def test_switching_before_streaming(
    naive_rig: tuple[Rig, NaiveClient], make_rig: Callable[..., Rig]
) -> None:
    _, naive = naive_rig
    assert naive.command(MavCmd.DO_SET_MODE, 1, 6, 0) == MavResult.TEMPORARILY_REJECTED
    good = make_rig()
    v = good.vehicle
    assert v.streamer.streaming_for_s() > 0  # the stream starts with the first position
    assert good.drive(v.set_offboard) is Outcome.SUCCESS
    assert v.in_offboard()


def test_a_pause_in_the_stream_during_a_dwell(
    naive_rig: tuple[Rig, NaiveClient], make_rig: Callable[..., Rig]
) -> None:
    rig, naive = naive_rig
    naive.stream((0.0, 0.0, 0.0), 1.2)
    assert naive.command(MavCmd.DO_SET_MODE, 1, 6, 0) == MavResult.ACCEPTED
    assert naive.command(MavCmd.COMPONENT_ARM_DISARM, 1) == MavResult.ACCEPTED
    naive.stream((0.0, 0.0, -1.5), 4.0)
    # The naive client "dwells" by sleeping in its only thread: no setpoints, and PX4 leaves
    # OFFBOARD within COM_OF_LOSS_T.
    assert rig.until(lambda: rig.server.call(lambda m: m.mode) is not Px4Mode.OFFBOARD, 3.0)
    naive.drain()

    good = make_rig()
    good.fly_up(1.5)
    good.vehicle.hold()
    good.pass_time(4.0)  # the agent does nothing for 4 s; the sender thread keeps streaming
    assert good.vehicle.in_offboard()
    assert good.model(lambda m: m.mode) is Px4Mode.OFFBOARD
    assert good.vehicle.fault() is None


def test_accepted_is_not_the_mode(
    naive_rig: tuple[Rig, NaiveClient], make_rig: Callable[..., Rig]
) -> None:
    def accept_but_ignore(m: object) -> None:
        # A PX4 that ACKs the mode change but does not (or cannot) switch.
        m._set_mode = lambda *a, **k: MavResult.ACCEPTED  # type: ignore[attr-defined]

    rig, naive = naive_rig
    rig.server.call(accept_but_ignore)
    naive.stream((0.0, 0.0, 0.0), 1.2)
    naive_believes_offboard = naive.command(MavCmd.DO_SET_MODE, 1, 6, 0) == MavResult.ACCEPTED
    naive.stream((0.0, 0.0, 0.0), 1.2)
    assert naive_believes_offboard and naive.heartbeat.custom_mode != OFFBOARD_WORD

    good = make_rig()
    good.server.call(accept_but_ignore)
    assert good.drive(good.vehicle.set_offboard) is Outcome.FAILURE
    assert good.vehicle.last_note("set_offboard") == (
        "timed out waiting for OFFBOARD in the HEARTBEAT"
    )
    assert not good.vehicle.in_offboard()


def test_the_wrong_target_system(
    naive_rig: tuple[Rig, NaiveClient], make_rig: Callable[..., Rig]
) -> None:
    _, naive = naive_rig
    # Broadcast (0) and another system id get no ACK at all from PX4.
    assert naive.command(MavCmd.COMPONENT_ARM_DISARM, 1, target=0) is None
    assert naive.command(MavCmd.COMPONENT_ARM_DISARM, 1, target=2) is None
    good = make_rig()
    assert good.drive(good.vehicle.arm) is Outcome.SUCCESS
    assert (MavCmd.COMPONENT_ARM_DISARM, 0) in good.server.commands_seen


def test_enu_ned_signs(naive_rig: tuple[Rig, NaiveClient], make_rig: Callable[..., Rig]) -> None:
    # Target: 3 m east, 1 m north, 2 m up of the vehicle's origin (ENU world (13, 21, 3)).
    target_enu = (ORIGIN[0] + 3.0, ORIGIN[1] + 1.0, ORIGIN[2] + 2.0)
    rig, naive = naive_rig
    naive.stream((0.0, 0.0, 0.0), 1.2)
    naive.command(MavCmd.DO_SET_MODE, 1, 6, 0)
    naive.command(MavCmd.COMPONENT_ARM_DISARM, 1)
    naive.stream((3.0, 1.0, 2.0), 6.0)  # ENU offsets sent as if they were NED
    pos = rig.server.call(lambda m: tuple(m.pos))
    assert math.dist(pos, (1.0, 3.0, -2.0)) > 3.0  # wrong place: north 3, east 1, on the ground

    good = make_rig()
    good.fly_up(1.0)
    assert good.drive(lambda: good.vehicle.goto(target_enu)) is Outcome.SUCCESS
    ned = good.model(lambda m: tuple(m.pos))
    assert math.dist(ned, (1.0, 3.0, -2.0)) < 0.35  # north 1, east 3, 2 m up (z down)
    assert math.dist(good.vehicle.position_m(), target_enu) < 0.35
