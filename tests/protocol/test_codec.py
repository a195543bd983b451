"""Every message survives its encoding exactly; anything else is a ProtocolError, never a crash."""

from __future__ import annotations

import dataclasses
import math

import msgpack
import pytest
from hypothesis import given
from hypothesis import strategies as st

from missionctl.errors import ProtocolError
from missionctl.protocol import (
    PROTOCOL_VERSION,
    AgentCommand,
    Announce,
    Award,
    Beacon,
    Bid,
    Cancel,
    Command,
    Finished,
    Heartbeat,
    Join,
    Started,
    TaskInfo,
    VehicleFlags,
    Welcome,
    decode,
    encode,
)
from missionctl.protocol.codec import KINDS

names = st.text(min_size=1, max_size=12)
coords = st.floats(allow_nan=False, allow_infinity=False, width=64)
vec3 = st.tuples(coords, coords, coords)
times = st.floats(min_value=0, max_value=1e6, allow_nan=False)
seqs = st.integers(min_value=0, max_value=2**62)
flags = st.integers(min_value=0, max_value=31).map(VehicleFlags)
tasks = st.builds(
    TaskInfo,
    id=names,
    location_m=vec3,
    type=names,
    dwell_s=times,
    requires=st.none() | names,
    priority=times,
)
messages = st.one_of(
    st.builds(
        Announce,
        round=seqs,
        tasks=st.tuples(tasks) | st.tuples(tasks, tasks),
        since=seqs,
        withdrawn=st.tuples() | st.tuples(names),
        best=seqs,
        keep=st.tuples() | st.tuples(names, names),
    ),
    st.builds(Bid, round=seqs, agent=names, lengths_m=st.dictionaries(names, times, max_size=5)),
    st.builds(Award, agent=names, seq=seqs, round=seqs, queue=st.tuples() | st.tuples(tasks)),
    st.builds(Cancel, agent=names, seq=seqs, task=names, reason=names),
    st.builds(Command, agent=names, seq=seqs, command=st.sampled_from(AgentCommand)),
    st.builds(Started, agent=names, task=names, t_s=times, seq=seqs),
    st.builds(Finished, agent=names, task=names, t_s=times),
    st.builds(
        Heartbeat,
        agent=names,
        t_s=times,
        position_m=vec3,
        state=names,
        executing=st.none() | names,
        queue=st.lists(names, max_size=4).map(tuple),
        battery=st.none() | st.floats(0, 1),
        tree_type=names,
        tree=st.text(alphabet="SFR-", max_size=30),
        command=st.none() | st.sampled_from(AgentCommand),
        seq=seqs,
        distance_m=st.none() | times,
        flags=flags,
    ),
    st.builds(Join, agent=names, incarnation=st.integers(-(2**63), 2**63 - 1), seq=seqs),
    st.builds(
        Welcome,
        agent=names,
        incarnation=seqs,
        coordinator=seqs,
        t_s=st.none() | times,
        time_scale=st.floats(min_value=0.01, max_value=1000),
        seq=seqs,
        position_m=st.none() | vec3,
        flags=flags,
    ),
    st.builds(Beacon, coordinator=seqs, t_s=times, state=names),
)


@given(messages)
def test_a_message_decodes_to_itself(message: object) -> None:
    assert decode(encode(message)) == message  # type: ignore[arg-type]


@given(st.binary(max_size=64))
def test_garbage_is_a_protocol_error(data: bytes) -> None:
    try:
        message = decode(data)
    except ProtocolError:
        return  # refused by name; anything else raised fails the test
    assert type(message) in KINDS


@given(messages, st.integers(min_value=0, max_value=200), st.integers(min_value=0, max_value=255))
def test_a_corrupted_message_decodes_or_is_a_protocol_error(
    message: object, where: int, byte: int
) -> None:
    data = bytearray(encode(message))  # type: ignore[arg-type]
    data[where % len(data)] = byte
    try:
        decoded = decode(bytes(data))
    except ProtocolError:
        return
    assert type(decoded) in KINDS


def test_a_heartbeat_is_compact() -> None:
    hb = Heartbeat(
        "uav1",
        123.4,
        (12.5, 30.25, 2.0),
        "to task",
        "T4",
        ("T6",),
        None,
        "inspect",
        "S" * 40,
        seq=57,
        distance_m=181.25,
        flags=VehicleFlags.FLYING | VehicleFlags.ARMED | VehicleFlags.OFFBOARD,
    )
    assert len(encode(hb)) < 110


def test_unknown_flags_are_refused() -> None:
    data = msgpack.packb([PROTOCOL_VERSION, 10, "a", 1, 2, None, 1.0, 3, None, 64])
    with pytest.raises(ProtocolError, match="welcome: flags: unknown bits in 64"):
        decode(data)


@pytest.mark.parametrize(
    ("items", "message"),
    [
        ([3, 6, "a", "T1", 1.0], f"protocol version 3; this side speaks {PROTOCOL_VERSION}"),
        ([PROTOCOL_VERSION, 99, "a"], "unknown message kind 99"),
        ([PROTOCOL_VERSION, 6, "a", "T1"], "a started message has 4 fields, not 2"),
        ([PROTOCOL_VERSION, 6, "a", 7, 1.0, 0], "started: task must be a string, not int"),
        ([PROTOCOL_VERSION, 6, "a", "T1", 1.0, -1], "started: seq must not be negative, not -1"),
        ([PROTOCOL_VERSION, 11, 7, math.inf, "running"], "beacon: t_s must be finite, not inf"),
        (
            [PROTOCOL_VERSION, 10, "a", 1, 2, None, 0.0, 3, None, 0],
            "welcome: time_scale must be positive, not 0.0",
        ),
        ([PROTOCOL_VERSION, 7, "a", "T1", math.nan], "finished: t_s must be finite, not nan"),
        ([PROTOCOL_VERSION, 5, "a", 1, "fly"], "command: command: unknown command 'fly'"),
        ({"v": 1}, "a message is an array [version, kind, field...]"),
    ],
)
def test_a_malformed_message_is_named(items: object, message: str) -> None:
    with pytest.raises(ProtocolError) as info:
        decode(msgpack.packb(items))
    assert str(info.value) == message


def test_bytes_that_are_not_messagepack_are_named() -> None:
    with pytest.raises(ProtocolError, match="not a MessagePack message"):
        decode(b"\xc1")


def test_a_heartbeat_repeats_finished_tasks_and_leaves_out_none() -> None:
    hb = Heartbeat("uav1", 1.5, (0.0, 0.0, 1.0), "to task", "T2", (), None, "inspect", "S")
    repeated = dataclasses.replace(hb, finished=(("T1", 40.25), ("T4", 58.5)))
    assert decode(encode(repeated)) == repeated
    assert decode(encode(hb)) == hb
    assert len(encode(hb)) + 2 < len(encode(repeated))
    assert encode(hb)[0] == 0x9F  # 15 items: a one-byte array header, as before the field
    bad = msgpack.packb([*msgpack.unpackb(encode(hb)), [["T1"]]])
    with pytest.raises(ProtocolError, match=r"^heartbeat: a finished task has 2 fields"):
        decode(bad)
