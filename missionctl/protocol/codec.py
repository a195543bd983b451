"""The one encoding of every message: a MessagePack array ``[version, kind, field...]``.

Fields follow in the order of the message's dataclass (``docs/protocol.md`` has the table). A
:class:`~missionctl.protocol.messages.TaskInfo` is the array ``[id, [x, y, z], type, dwell_s,
requires, priority]``; a heartbeat's tree is ``[count, bytes]``, two bits per node (``-`` 0,
``S`` 1, ``F`` 2, ``R`` 3; four nodes to a byte, the first in the low bits). Floats travel as
IEEE doubles, so a decoded message equals the one sent. :func:`decode` checks the version, the
kind and every field's type, and raises :class:`~missionctl.errors.ProtocolError` naming what is
wrong; it never raises anything else.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import lru_cache
from typing import Any

import msgpack

from missionctl.errors import ProtocolError
from missionctl.protocol.messages import (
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
    Message,
    Started,
    TaskInfo,
    VehicleFlags,
    Welcome,
)
from missionctl.spec.model import Vec3

__all__ = ["KINDS", "decode", "encode"]

#: The kind number of each message type on the wire (never reuse a number).
KINDS: dict[type, int] = {
    Announce: 1,
    Bid: 2,
    Award: 3,
    Cancel: 4,
    Command: 5,
    Started: 6,
    Finished: 7,
    Heartbeat: 8,
    Join: 9,
    Welcome: 10,
    Beacon: 11,
}


_CODE = {"-": 0, "S": 1, "F": 2, "R": 3}
_LETTER = "-SFR"


@lru_cache(maxsize=1024)
def _packed(letters: str) -> bytes:
    out = bytearray((len(letters) + 3) // 4)
    for i, ch in enumerate(letters):
        out[i // 4] |= _CODE[ch] << (2 * (i % 4))
    return bytes(out)


def _pack_tree(letters: str) -> list[Any]:
    """Status letters as 2-bit codes, four to a byte: ``[count, bytes]``.

    A tree's statuses change only when it is ticked, so heartbeats repeat a few strings: both
    directions are memoized.
    """
    return [len(letters), _packed(letters)]


@lru_cache(maxsize=1024)
def _letters(n: int, packed: bytes) -> str:
    return "".join(_LETTER[(packed[i // 4] >> (2 * (i % 4))) & 3] for i in range(n))


def _unpack_tree(v: Any) -> str:
    f = _list(v, "tree")
    if len(f) != 2 or not isinstance(f[1], bytes):
        raise ProtocolError("tree must be [count, bytes]")
    n, packed = _int(f[0], "tree count"), f[1]
    if not 0 <= n <= 4 * len(packed) or len(packed) != (n + 3) // 4:
        raise ProtocolError(f"tree: {len(packed)} bytes cannot hold {n} statuses")
    return _letters(n, packed)


def _task(t: TaskInfo) -> list[Any]:
    return [t.id, list(t.location_m), t.type, t.dwell_s, t.requires, t.priority]


def _fields(m: Message) -> list[Any]:
    if isinstance(m, Heartbeat):
        return [
            m.agent,
            m.t_s,
            list(m.position_m),
            m.state,
            m.executing,
            list(m.queue),
            m.battery,
            m.tree_type,
            _pack_tree(m.tree),
            None if m.command is None else m.command.value,
            m.seq,
            m.distance_m,
            int(m.flags),
            # Only when there are some: 15 items are MessagePack's one-byte array header.
            *([[[tid, t] for tid, t in m.finished]] if m.finished else []),
        ]
    if isinstance(m, Announce):
        return [
            m.round,
            [_task(t) for t in m.tasks],
            m.since,
            list(m.withdrawn),
            m.best,
            list(m.keep),
        ]
    if isinstance(m, Bid):
        return [m.round, m.agent, m.lengths_m]
    if isinstance(m, Award):
        return [m.agent, m.seq, m.round, [_task(t) for t in m.queue]]
    if isinstance(m, Cancel):
        return [m.agent, m.seq, m.task, m.reason]
    if isinstance(m, Command):
        return [m.agent, m.seq, m.command.value]
    if isinstance(m, Started):
        return [m.agent, m.task, m.t_s, m.seq]
    if isinstance(m, Finished):
        return [m.agent, m.task, m.t_s]
    if isinstance(m, Join):
        return [m.agent, m.incarnation, m.seq]
    if isinstance(m, Welcome):
        where = None if m.position_m is None else list(m.position_m)
        return [
            m.agent,
            m.incarnation,
            m.coordinator,
            m.t_s,
            m.time_scale,
            m.seq,
            where,
            int(m.flags),
        ]
    return [m.coordinator, m.t_s, m.state]  # Beacon


def encode(message: Message) -> bytes:
    """The bytes of ``message``: ``[PROTOCOL_VERSION, kind, field...]`` in MessagePack."""
    return msgpack.packb([PROTOCOL_VERSION, KINDS[type(message)], *_fields(message)])


# -- decoding: every value is checked, so a malformed message is a ProtocolError, not a crash ----


def _str(v: Any, what: str) -> str:
    if not isinstance(v, str):
        raise ProtocolError(f"{what} must be a string, not {type(v).__name__}")
    return v


def _opt_str(v: Any, what: str) -> str | None:
    return None if v is None else _str(v, what)


def _int(v: Any, what: str) -> int:
    if not isinstance(v, int) or isinstance(v, bool):
        raise ProtocolError(f"{what} must be an integer, not {type(v).__name__}")
    return v


def _num(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ProtocolError(f"{what} must be a number, not {type(v).__name__}")
    return float(v)


def _finite(v: Any, what: str) -> float:
    x = _num(v, what)
    if not math.isfinite(x):
        raise ProtocolError(f"{what} must be finite, not {x}")
    return x


def _opt_num(v: Any, what: str) -> float | None:
    return None if v is None else _finite(v, what)


def _flags(v: Any) -> VehicleFlags:
    n = _int(v, "flags")
    if not 0 <= n < 2 * max(VehicleFlags):
        raise ProtocolError(f"flags: unknown bits in {n}")
    return VehicleFlags(n)


def _list(v: Any, what: str) -> list[Any]:
    if not isinstance(v, list):
        raise ProtocolError(f"{what} must be an array, not {type(v).__name__}")
    return v


def _vec(v: Any, what: str) -> Vec3:
    items = _list(v, what)
    if len(items) != 3:
        raise ProtocolError(f"{what} must have 3 coordinates, not {len(items)}")
    return (_finite(items[0], what), _finite(items[1], what), _finite(items[2], what))


def _strs(v: Any, what: str) -> tuple[str, ...]:
    return tuple(_str(x, what) for x in _list(v, what))


def _command(v: Any, what: str) -> AgentCommand:
    try:
        return AgentCommand(_str(v, what))
    except ValueError:
        raise ProtocolError(f"{what}: unknown command {v!r}") from None


def _task_info(v: Any) -> TaskInfo:
    f = _list(v, "task")
    if len(f) != 6:
        raise ProtocolError(f"a task has 6 fields, not {len(f)}")
    return TaskInfo(
        id=_str(f[0], "task id"),
        location_m=_vec(f[1], "task location_m"),
        type=_str(f[2], "task type"),
        dwell_s=_finite(f[3], "task dwell_s"),
        requires=_opt_str(f[4], "task requires"),
        priority=_finite(f[5], "task priority"),
    )


def _lengths(v: Any) -> dict[str, float]:
    if not isinstance(v, dict):
        raise ProtocolError(f"bid lengths_m must be a map, not {type(v).__name__}")
    # Fast path for a bid of 500 tasks from each of 50 agents every round: string keys and
    # finite floats (x - x is 0.0 only for a finite x), checked without a call per entry.
    keys, values = v.keys(), v.values()
    if all(type(k) is str for k in keys) and all(type(x) is float and x - x == 0.0 for x in values):
        return dict(v)
    return {_str(k, "bid task id"): _finite(x, "bid length") for k, x in v.items()}


def _heartbeat(f: list[Any]) -> Heartbeat:
    # Fast path for the message every agent sends every step: exact types, finite numbers
    # (x - x is 0.0 only for a finite x). Anything else takes the field-by-field path below,
    # which accepts integers for numbers and names what is wrong.
    agent, t_s, pos, state, executing, queue, battery, tree_type, tree, command = f[:10]
    seq, distance, flags = f[10:13]
    finished = f[13] if len(f) > 13 else []
    if (
        type(agent) is str
        and type(t_s) is float
        and t_s - t_s == 0.0
        and type(pos) is list
        and len(pos) == 3
        and type(pos[0]) is float
        and type(pos[1]) is float
        and type(pos[2]) is float
        and pos[0] - pos[0] + pos[1] - pos[1] + pos[2] - pos[2] == 0.0
        and type(state) is str
        and (executing is None or type(executing) is str)
        and type(queue) is list
        and all(type(q) is str for q in queue)
        and battery is None
        and type(tree_type) is str
        and command is None
        and type(seq) is int
        and seq >= 0
        and (distance is None or (type(distance) is float and distance - distance == 0.0))
        and type(flags) is int
        and type(finished) is list
        and not finished
    ):
        return Heartbeat(
            agent,
            t_s,
            (pos[0], pos[1], pos[2]),
            state,
            executing,
            tuple(queue),
            None,
            tree_type,
            _unpack_tree(tree),
            None,
            seq,
            distance,
            _flags(flags),
        )
    return Heartbeat(
        agent=_str(f[0], "agent"),
        t_s=_finite(f[1], "t_s"),
        position_m=_vec(f[2], "position_m"),
        state=_str(f[3], "state"),
        executing=_opt_str(f[4], "executing"),
        queue=_strs(f[5], "queue"),
        battery=_opt_num(f[6], "battery"),
        tree_type=_str(f[7], "tree_type"),
        tree=_unpack_tree(f[8]),
        command=None if f[9] is None else _command(f[9], "command"),
        seq=_seq(f[10], "seq"),
        distance_m=_opt_num(f[11], "distance_m"),
        flags=_flags(f[12]),
        finished=tuple(_finish(x) for x in _list(f[13] if len(f) > 13 else [], "finished")),
    )


def _finish(v: Any) -> tuple[str, float]:
    pair = _list(v, "finished")
    if len(pair) != 2:
        raise ProtocolError(f"a finished task has 2 fields (id, t_s), not {len(pair)}")
    return _str(pair[0], "finished task id"), _finite(pair[1], "finished t_s")


def _seq(v: Any, what: str) -> int:
    n = _int(v, what)
    if n < 0:
        raise ProtocolError(f"{what} must not be negative, not {n}")
    return n


def _welcome(f: list[Any]) -> Welcome:
    return Welcome(
        agent=_str(f[0], "agent"),
        incarnation=_int(f[1], "incarnation"),
        coordinator=_int(f[2], "coordinator"),
        t_s=_opt_num(f[3], "t_s"),
        time_scale=_positive(f[4], "time_scale"),
        seq=_seq(f[5], "seq"),
        position_m=None if f[6] is None else _vec(f[6], "position_m"),
        flags=_flags(f[7]),
    )


def _positive(v: Any, what: str) -> float:
    x = _finite(v, what)
    if x <= 0:
        raise ProtocolError(f"{what} must be positive, not {x}")
    return x


_DECODERS: dict[int, tuple[str, int, Callable[[list[Any]], Message]]] = {
    1: (
        "announce",
        6,
        lambda f: Announce(
            _int(f[0], "round"),
            tuple(map(_task_info, _list(f[1], "tasks"))),
            _int(f[2], "since"),
            _strs(f[3], "withdrawn"),
            _int(f[4], "best"),
            _strs(f[5], "keep"),
        ),
    ),
    2: ("bid", 3, lambda f: Bid(_int(f[0], "round"), _str(f[1], "agent"), _lengths(f[2]))),
    3: (
        "award",
        4,
        lambda f: Award(
            _str(f[0], "agent"),
            _int(f[1], "seq"),
            _int(f[2], "round"),
            tuple(map(_task_info, _list(f[3], "queue"))),
        ),
    ),
    4: (
        "cancel",
        4,
        lambda f: Cancel(
            _str(f[0], "agent"), _int(f[1], "seq"), _str(f[2], "task"), _str(f[3], "reason")
        ),
    ),
    5: (
        "command",
        3,
        lambda f: Command(_str(f[0], "agent"), _int(f[1], "seq"), _command(f[2], "command")),
    ),
    6: (
        "started",
        4,
        lambda f: Started(
            _str(f[0], "agent"), _str(f[1], "task"), _finite(f[2], "t_s"), _seq(f[3], "seq")
        ),
    ),
    7: (
        "finished",
        3,
        lambda f: Finished(_str(f[0], "agent"), _str(f[1], "task"), _finite(f[2], "t_s")),
    ),
    8: ("heartbeat", 13, _heartbeat),
    9: (
        "join",
        3,
        lambda f: Join(_str(f[0], "agent"), _int(f[1], "incarnation"), _seq(f[2], "seq")),
    ),
    10: ("welcome", 8, _welcome),
    11: (
        "beacon",
        3,
        lambda f: Beacon(_int(f[0], "coordinator"), _finite(f[1], "t_s"), _str(f[2], "state")),
    ),
}


#: The last bytes decoded and their message: a broadcast reaches every agent as the same bytes.
_last: tuple[bytes, Message] | None = None
#: Kinds whose last field may be left out when empty (a heartbeat's ``finished``).
_OPTIONAL_LAST = frozenset({KINDS[Heartbeat]})


def decode(data: bytes) -> Message:
    """The message encoded in ``data``.

    Raises
    ------
    ProtocolError
        The bytes are not MessagePack, not an array ``[version, kind, ...]``, of another protocol
        version, of an unknown kind, or a field is missing, extra or of the wrong type.
    """
    global _last
    last = _last
    if last is not None and last[0] == data:
        return last[1]  # messages are immutable: the same bytes decode to the same message
    message = _decode(data)
    _last = (data, message)
    return message


def _decode(data: bytes) -> Message:
    try:
        items = msgpack.unpackb(data, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types for garbage
        raise ProtocolError(f"not a MessagePack message ({type(exc).__name__}: {exc})") from None
    if not isinstance(items, list) or len(items) < 2:
        raise ProtocolError("a message is an array [version, kind, field...]")
    version, kind = items[0], items[1]
    if version != PROTOCOL_VERSION:
        raise ProtocolError(f"protocol version {version!r}; this side speaks {PROTOCOL_VERSION}")
    entry = _DECODERS.get(kind) if isinstance(kind, int) else None
    if entry is None:
        raise ProtocolError(f"unknown message kind {kind!r}")
    name, count, build = entry
    fields = items[2:]
    if len(fields) != count and not (kind in _OPTIONAL_LAST and len(fields) == count + 1):
        raise ProtocolError(f"a {name} message has {count} fields, not {len(fields)}")
    try:
        return build(fields)
    except ProtocolError as exc:
        raise ProtocolError(f"{name}: {exc}") from None
