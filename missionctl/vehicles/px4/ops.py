"""The dispatcher's commands as polled operations, and its tuning.

Every command of :class:`~missionctl.vehicles.px4.backend.Px4Vehicle` is non-blocking: the first
call starts an :class:`Op`, later calls read what the link heard, until the op settles (SUCCESS
or FAILURE, with a note that says why). :class:`OpBook` keeps one op per kind of command.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

from missionctl.mavlink import ScaledClock
from missionctl.outcome import Outcome
from missionctl.vehicles.px4.commands import CommandState, PendingCommand
from missionctl.vehicles.px4.link import Px4Link

__all__ = ["Op", "OpBook", "Px4Tuning"]


@dataclass(frozen=True)
class Px4Tuning:
    """Tolerances and timeouts of the dispatcher (clock seconds, metres, m/s)."""

    arrival_tolerance_m: float = 0.15
    """Tighter than the agent's "at a point" tolerance (0.25 m), so that arrived means at."""
    arrival_speed_mps: float = 0.2
    arrival_samples: int = 10
    """Consecutive LOCAL_POSITION_NED samples (30 Hz) close and slow enough to count as arrived."""
    stream_before_offboard_s: float = 1.0
    confirm_timeout_s: float = 3.0
    """How long a heartbeat (or HOME_POSITION) may take to confirm an ACCEPTED command."""
    link_timeout_s: float = 3.0
    ack_timeout_s: float = 1.0
    retries: int = 5
    setpoint_rate_hz: float = 20.0
    land_timeout_s: float = 120.0
    settle_before_land_s: float = 5.0
    """At most this long to come to rest over the landing point before NAV_LAND."""
    stale_op_s: float = 2.0
    """A command not polled for this long is abandoned: the next call starts it afresh."""
    odometry_step_m: float = 0.05
    """Distance flown counts moves of at least this much, so sensor noise adds nothing."""


@dataclass
class Op:
    """One command in progress."""

    key: object
    started_s: float
    polled_s: float = 0.0
    cmd: PendingCommand | None = None
    outcome: Outcome = Outcome.RUNNING
    note: str = ""
    extra: dict[str, float] = field(default_factory=dict)


class OpBook:
    """The ops in progress of one vehicle (mixed into :class:`Px4Vehicle`)."""

    clock: ScaledClock
    tuning: Px4Tuning
    link: Px4Link
    _lock: threading.RLock
    _ops: dict[str, Op]

    def _op(self, kind: str, key: object) -> Op:
        """The op of this kind for ``key``, started now if absent, finished or for another key."""
        now = self.clock.now_s()
        with self._lock:
            op = self._ops.get(kind)
            restart = (
                op is None
                or op.key != key
                or op.outcome is Outcome.FAILURE
                # The tree stopped asking (its condition came true, or it was pre-empted):
                # what this op waited for is history now.
                or (op.outcome is Outcome.RUNNING and now - op.polled_s > self.tuning.stale_op_s)
            )
            if restart:
                op = Op(key=key, started_s=now)
                self._ops[kind] = op
            assert op is not None
            op.polled_s = now
            return op

    def _finish(self, op: Op, outcome: Outcome, *, note: str = "", keep: bool = True) -> Outcome:
        with self._lock:
            op.outcome, op.note = outcome, note
            if not keep:
                for kind, value in list(self._ops.items()):
                    if value is op:
                        del self._ops[kind]
        return outcome

    def _settle(self, op: Op, what: str) -> Outcome | None:
        """FAILURE if the op's command was refused or never answered, else None."""
        assert op.cmd is not None
        if op.cmd.state is CommandState.REFUSED:
            texts = [t for _, _, t in list(self.link.statustexts)[-3:]]
            return self._finish(op, Outcome.FAILURE, note=f"{what}: {op.cmd.result_name} {texts}")
        if op.cmd.state is CommandState.NO_ACK:
            return self._finish(op, Outcome.FAILURE, note=f"{what}: no COMMAND_ACK")
        return None

    def _confirm_s(self, op: Op) -> float:
        assert op.cmd is not None and op.cmd.acked_s is not None
        return op.cmd.acked_s - op.started_s + self.tuning.confirm_timeout_s

    def _time_out(self, op: Op, what: str, limit_s: float) -> Outcome:
        if self.clock.now_s() - op.started_s > limit_s:
            return self._finish(op, Outcome.FAILURE, note=f"timed out waiting for {what}")
        return Outcome.RUNNING

    def last_note(self, kind: str) -> str:
        """Why the last ``kind`` command (``arm``, ``goto`` ...) failed, for logs."""
        with self._lock:
            op = self._ops.get(kind)
            return "" if op is None else op.note
