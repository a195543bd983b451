"""COMMAND_LONG with the exact target, retries with ``confirmation`` + 1, and ACK matching.

A command is a small state machine the backend polls: PENDING until an ACK settles it. PX4's
MAV_RESULT_TEMPORARILY_REJECTED is a refusal like DENIED, not a reason to keep trying: the
behaviour tree decides whether to try again.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from missionctl.mavlink import MavComponent, MavResult
from missionctl.vehicles.px4.link import Px4Link

__all__ = ["CommandChannel", "CommandState", "PendingCommand"]


class CommandState(Enum):
    """Where one command stands."""

    PENDING = "pending"
    """Sent; no final ACK yet (retrying while none comes)."""
    ACCEPTED = "accepted"
    """MAV_RESULT_ACCEPTED. For a mode change this is *not* the mode: check the heartbeat."""
    REFUSED = "refused"
    """Any other final result, TEMPORARILY_REJECTED included."""
    NO_ACK = "no_ack"
    """No ACK after every retry."""


@dataclass
class PendingCommand:
    command: int
    params: tuple[float, ...]
    sent_s: float
    confirmation: int = 0
    state: CommandState = CommandState.PENDING
    result: int | None = None
    acked_s: float | None = None
    attempts: int = field(default=1)

    @property
    def result_name(self) -> str:
        if self.result is None:
            return "none"
        try:
            return MavResult(self.result).name
        except ValueError:
            return str(self.result)


class CommandChannel:
    """Sends COMMAND_LONG to one vehicle and settles each command from its COMMAND_ACK."""

    def __init__(self, link: Px4Link, *, ack_timeout_s: float = 1.0, retries: int = 5) -> None:
        self.link = link
        self.ack_timeout_s = ack_timeout_s
        self.retries = retries
        self._lock = threading.Lock()
        self._pending: dict[int, PendingCommand] = {}
        link.add_listener(self._on_message)
        link.add_service(self._service)

    def send(self, command: int, *params: float) -> PendingCommand:
        """Send ``command`` with up to seven params (padded with 0); it replaces any pending one."""
        full = tuple(float(p) for p in params) + (0.0,) * (7 - len(params))
        cmd = PendingCommand(command, full, self.link.clock.now_s())
        with self._lock:
            self._pending[command] = cmd
        self._transmit(cmd)
        return cmd

    def forget(self, command: int) -> None:
        """Stop retrying ``command``: its effect was seen (the heartbeat says armed) without ACK."""
        with self._lock:
            self._pending.pop(command, None)

    def _transmit(self, cmd: PendingCommand) -> None:
        # target_component 1: the autopilot. PX4 ignores a command for another system (or 0).
        self.link.send(
            "command_long",
            self.link.system_id,
            MavComponent.AUTOPILOT1,
            cmd.command,
            cmd.confirmation,
            *cmd.params,
        )

    def _on_message(self, msg: Any, now_s: float) -> None:
        if msg.get_type() != "COMMAND_ACK":
            return
        target = getattr(msg, "target_system", 0)
        if target not in (0, self.link.source_system):
            return  # an ACK for another GCS
        with self._lock:
            cmd = self._pending.get(msg.command)
            if cmd is None or cmd.state is not CommandState.PENDING:
                return  # a duplicate or late ACK
            cmd.result, cmd.acked_s = msg.result, now_s
            if msg.result == MavResult.IN_PROGRESS:
                cmd.sent_s = now_s  # still alive: restart the timeout, do not resend
                return
            accepted = msg.result == MavResult.ACCEPTED
            cmd.state = CommandState.ACCEPTED if accepted else CommandState.REFUSED

    def _service(self, now_s: float) -> None:
        resend: list[PendingCommand] = []
        with self._lock:
            for cmd in self._pending.values():
                if cmd.state is not CommandState.PENDING or now_s - cmd.sent_s < self.ack_timeout_s:
                    continue
                if cmd.attempts > self.retries:
                    cmd.state = CommandState.NO_ACK
                    continue
                # MAVLink's retry rule: same command, confirmation incremented.
                cmd.confirmation = min(cmd.confirmation + 1, 255)
                cmd.attempts += 1
                cmd.sent_s = now_s
                resend.append(cmd)
        for cmd in resend:
            self._transmit(cmd)
