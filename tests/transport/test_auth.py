"""Frames sealed with the mission key: a stranger's, a moved, a corrupted or a replayed frame is
dropped and counted, never raised."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from missionctl.errors import TransportError
from missionctl.protocol import Heartbeat, encode
from missionctl.transport.auth import FRESHNESS_S, OVERHEAD, Authenticator, mission_key

KEY = bytes(range(32))
TOPIC = "missionctl/field_demo/heartbeat/uav1"
MESSAGE = encode(Heartbeat("uav1", 12.0, (1.0, 2.0, 3.0), "to task", "T1", (), None, "inspect", ""))


class Clock:
    """A wall clock in microseconds that the test moves."""

    def __init__(self, us: int = 1_700_000_000_000_000) -> None:
        self.us = us

    def __call__(self) -> int:
        return self.us


def test_a_sealed_message_opens_once_on_its_topic() -> None:
    clock = Clock()
    sender, receiver = Authenticator(KEY, wall_us=clock), Authenticator(KEY, wall_us=clock)
    frame = sender.seal(TOPIC, MESSAGE)
    assert len(frame) == len(MESSAGE) + OVERHEAD
    assert receiver.open(TOPIC, frame) == MESSAGE
    assert receiver.open(TOPIC, frame) is None  # the same frame again: a replay
    assert (receiver.unauthenticated, receiver.replayed) == (0, 1)


def test_a_strangers_frame_and_a_moved_frame_are_unauthenticated() -> None:
    clock = Clock()
    stranger, receiver = Authenticator(b"x" * 32, wall_us=clock), Authenticator(KEY, wall_us=clock)
    assert receiver.open(TOPIC, stranger.seal(TOPIC, MESSAGE)) is None
    moved = Authenticator(KEY, wall_us=clock).seal("missionctl/field_demo/heartbeat/uav2", MESSAGE)
    assert receiver.open(TOPIC, moved) is None
    assert receiver.open(TOPIC, MESSAGE) is None  # not sealed at all
    assert receiver.open(TOPIC, b"") is None
    assert (receiver.unauthenticated, receiver.replayed) == (4, 0)


def test_an_older_frame_after_a_newer_one_is_a_replay() -> None:
    clock = Clock()
    sender, receiver = Authenticator(KEY, wall_us=clock), Authenticator(KEY, wall_us=clock)
    old = sender.seal(TOPIC, MESSAGE)
    clock.us += 1_000_000
    new = sender.seal(TOPIC, MESSAGE)
    assert receiver.open(TOPIC, new) == MESSAGE
    assert receiver.open(TOPIC, old) is None
    assert receiver.replayed == 1


def test_stamps_grow_even_when_the_clock_stands_still_or_goes_back() -> None:
    clock = Clock()
    sender, receiver = Authenticator(KEY, wall_us=clock), Authenticator(KEY, wall_us=clock)
    frames = [sender.seal(TOPIC, MESSAGE) for _ in range(3)]
    clock.us -= 5_000_000
    frames.append(sender.seal(TOPIC, MESSAGE))
    assert [receiver.open(TOPIC, f) for f in frames] == [MESSAGE] * 4


def test_a_receiver_that_just_started_refuses_a_frame_recorded_long_ago() -> None:
    clock = Clock()
    recorded = Authenticator(KEY, wall_us=clock).seal(TOPIC, MESSAGE)
    clock.us += int((FRESHNESS_S + 1) * 1e6)
    fresh_receiver = Authenticator(KEY, wall_us=clock)
    assert fresh_receiver.open(TOPIC, recorded) is None
    assert fresh_receiver.replayed == 1
    # Within the window, a first frame is taken (the machines' clocks agree that closely).
    clock.us -= 2_000_000
    assert Authenticator(KEY, wall_us=clock).open(TOPIC, recorded) == MESSAGE


@given(st.integers(min_value=0, max_value=200), st.integers(min_value=1, max_value=255))
def test_any_corrupted_byte_is_dropped(where: int, flip: int) -> None:
    clock = Clock()
    frame = bytearray(Authenticator(KEY, wall_us=clock).seal(TOPIC, MESSAGE))
    frame[where % len(frame)] ^= flip
    receiver = Authenticator(KEY, wall_us=clock)
    assert receiver.open(TOPIC, bytes(frame)) is None
    assert receiver.unauthenticated == 1


@given(st.binary(max_size=80))
def test_any_bytes_are_dropped_or_opened_never_raised(data: bytes) -> None:
    receiver = Authenticator(KEY, wall_us=Clock())
    assert receiver.open(TOPIC, data) is None
    assert receiver.unauthenticated + receiver.replayed == 1


def test_the_mission_key_comes_from_its_variable() -> None:
    assert mission_key("K", {"K": "00" * 32}) == bytes(32)
    assert len(mission_key("K", {"K": "a long enough passphrase"})) == 32
    with pytest.raises(TransportError) as unset:
        mission_key("MISSION_KEY", {})
    assert str(unset.value) == (
        "comms.zenoh.key_env: $MISSION_KEY is not set: every process of the mission needs the "
        "same mission key (64 hex digits, or a long passphrase); or set comms.zenoh.security to "
        "tls or none"
    )
    with pytest.raises(TransportError, match=r"\$K holds fewer than 16 characters"):
        mission_key("K", {"K": "short"})
