"""One emulated PX4 on UDP: MAVLink in and out at PX4's rates, with injected faults.

Port arrangement, as PX4 SITL's offboard link (``mavlink start -u 14580+i -o 14540+i``): the vehicle
binds its own port (14580+i, or any free port) and *sends* to the GCS port 14540+i on loopback. The
dispatcher binds that port with ``udpin:127.0.0.1:14540+i`` and answers to whoever talks to it, as
pymavlink's ``udpin`` does, so both sides work with no further configuration.

Whatever arrives, the vehicle goes on flying: an exception while handling a message is caught,
reported (``on_error``, else the ``missionctl.emulator`` logger) with the message, and kept in
:attr:`VehicleServer.errors`; only a bug in the physics or the streams stops the vehicle, which
then falls silent like a crashed autopilot (:attr:`VehicleServer.error`).
"""

from __future__ import annotations

import collections
import heapq
import itertools
import logging
import math
import select
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from missionctl.emulator.faults import VehicleFaults
from missionctl.emulator.params import Profile
from missionctl.emulator.services import Services
from missionctl.emulator.telemetry import Telemetry
from missionctl.emulator.vehicle import Px4Params, VehicleModel, finite_or, int_param
from missionctl.mavlink import (
    MavAutopilot,
    MavCmd,
    MavResult,
    MavSeverity,
    MavType,
    MsgId,
    ScaledClock,
)
from missionctl.mavlink.codec import check_signature_first, common

__all__ = ["VehicleServer"]

log = logging.getLogger("missionctl.emulator")
#: Errors kept per vehicle (the newest; a flood of bad messages must not grow memory).
_ERRORS_KEPT = 100
#: Commands kept in :attr:`VehicleServer.commands_seen` (the newest).
_COMMANDS_KEPT = 1000
#: A reboot's silence: shorter than the dispatcher's 3 s link timeout, so that the dispatcher
#: sees the reboot itself (the boot clock going back), not only a lost link.
_REBOOT_SILENCE_S = 2.0


class _Sink:
    """A file for pymavlink's encoder: keeps the last packed message."""

    def __init__(self) -> None:
        self.data = b""

    def write(self, buf: bytes) -> None:
        self.data = bytes(buf)


class VehicleServer:
    """A UDP MAVLink endpoint in front of a :class:`VehicleModel`, run in its own thread."""

    def __init__(
        self,
        *,
        system_id: int,
        gcs_address: tuple[str, int],
        clock: ScaledClock,
        bind_address: tuple[str, int] = ("127.0.0.1", 0),
        params: Px4Params | None = None,
        faults: VehicleFaults | None = None,
        seed: int = 0,
        obstacle: Callable[[tuple[float, float, float]], bool] | None = None,
        signing_key: bytes | None = None,
        spawn_enu_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
        on_error: Callable[[str], None] | None = None,
        profile: Profile = "gps-denied",
    ) -> None:
        self.system_id = system_id
        self.spawn_enu_m = spawn_enu_m
        self.gcs_address = gcs_address
        self.clock = clock
        self.params = params or Px4Params()
        """The parameters in force (PARAM_SET changes them; they survive a reboot, as in PX4)."""
        self.faults = faults or VehicleFaults()
        self.profile: Profile = profile
        self.on_error = on_error
        """Called at once (on the vehicle's thread) with each error; default: logged."""
        self._obstacle = obstacle
        self._seed = seed
        self._rng = np.random.default_rng(seed + 7919 * system_id)
        self._signing_key = signing_key
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(bind_address)
        self._sock.setblocking(False)
        self.bound_address: tuple[str, int] = self._sock.getsockname()
        self._mav = self._codec()
        self._queue: list[tuple[float, int, str, bytes]] = []  # (due_s, seq, direction, data)
        self._seq = itertools.count()
        self.model = self._new_model(self.clock.now_s())
        self._started_s = self.clock.now_s()
        self._now_s = self._started_s
        self.telemetry = Telemetry(self._mav, self._send_now)
        self.services = Services(self._mav, self._send_now, lambda: self.params, self._set_params)
        self._acks_dropped: dict[int, int] = {}
        self._rejected = 0
        self._silent_until_s = -math.inf
        self._pending_reboot_s: float | None = None
        self._took_off_at_s: float | None = None
        self._mode_changed = False
        self._rebooted = False
        self.reboots = 0
        """How many times this vehicle has rebooted (commanded, scripted or by a test)."""
        self.packets_in = self.packets_out = 0
        self.error: str | None = None
        """Why the emulator thread stopped on an exception, if it did."""
        self.errors: collections.deque[str] = collections.deque(maxlen=_ERRORS_KEPT)
        """The newest errors: messages it could not handle (it goes on) and a crash (it stops)."""
        self.commands_seen: collections.deque[tuple[int, int]] = collections.deque(
            maxlen=_COMMANDS_KEPT
        )
        """(MAV_CMD, confirmation) of the newest commands addressed to this vehicle, in order."""
        self._thread = threading.Thread(
            target=self._run, name=f"px4-emulator-{system_id}", daemon=True
        )

    # -- life cycle -----------------------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        self._sock.close()

    # -- test and fault hooks -----------------------------------------------------------------
    def call(self, fn: Callable[[VehicleModel], Any]) -> Any:
        """Run ``fn(model)`` under the server's lock (tests inspect or poke the model this way)."""
        with self._lock:
            return fn(self.model)

    def set_faults(self, faults: VehicleFaults) -> None:
        with self._lock:
            self.faults = faults

    def set_param(self, name: str, value: float) -> None:
        """Set PX4 parameter ``name`` as a PARAM_SET would (tests and rehearsals)."""
        from missionctl.emulator.params import write

        with self._lock:
            self._set_params(write(self.params, name, value))

    def reboot(self) -> None:
        """Go silent for a few seconds, then come back freshly booted (disarmed, no position)."""
        with self._lock:
            now = self.clock.now_s()
            self._silent_until_s = now + _REBOOT_SILENCE_S
            self._pending_reboot_s = now + _REBOOT_SILENCE_S

    # -- internals ------------------------------------------------------------------------------
    def _set_params(self, params: Px4Params) -> None:
        self.params = params
        self.model.params = params

    def _codec(self) -> Any:
        mav = common().MAVLink(_Sink(), srcSystem=self.system_id, srcComponent=1)
        mav.robust_parsing = True
        if self._signing_key is not None:
            mav.signing.secret_key = self._signing_key
            mav.signing.sign_outgoing = True
            mav.signing.link_id = 0
            mav.signing.timestamp = int((time.time() - 1420070400) * 100000)
            check_signature_first(mav)
        return mav

    def _new_model(self, now_s: float) -> VehicleModel:
        return VehicleModel(
            system_id=self.system_id,
            boot_s=now_s,
            params=self.params,
            seed=self._seed + self.system_id,
            obstacle=self._obstacle,
            profile=self.profile,
        )

    def _send(self, msg: Any, now_s: float) -> None:
        self._mav.send(msg)
        data = self._mav.file.data
        f = self.faults
        if f.loss_out and self._rng.random() < f.loss_out:
            return
        heapq.heappush(self._queue, (now_s + f.delay_out_s, next(self._seq), "out", data))

    def _send_now(self, msg: Any) -> None:
        self._send(msg, self._now_s)

    def _run(self) -> None:
        # A member of an elastic clock: a starved emulator must not wake to timers run out.
        with self.clock.member():
            try:
                self._loop()
            except Exception as exc:
                # Like a crashed autopilot: silent from now on (the dispatcher sees a link
                # loss), with the reason kept for whoever asks, not a traceback on stderr.
                self.error = f"{self._thread.name}: {exc!r}"
                self._report(f"{self.error} (the vehicle stopped)")

    def _loop(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                now = self._now_s = self.clock.now_s()
                self._receive(now)
                self._flush_queue(now)
                self._scripted_faults(now)
                self.model.step(now)
                if now >= self._silent_until_s:
                    self._periodic(now)
                wake = self._next_wake(now)
            timeout = max(0.0, (wake - self.clock.now_s()) / self.clock.time_scale)
            try:
                select.select([self._sock], [], [], min(timeout, 0.05))
            except (OSError, ValueError):
                return

    def _next_wake(self, now_s: float) -> float:
        wake = min(self.model.now_s + self.params.dt_s, self.telemetry.next_due_s())
        if self._queue:
            wake = min(wake, self._queue[0][0])
        return max(wake, now_s)

    def _receive(self, now_s: float) -> None:
        while True:
            try:
                data = self._sock.recv(65536)
            except (BlockingIOError, OSError):
                return
            f = self.faults
            if f.loss_in and self._rng.random() < f.loss_in:
                continue
            heapq.heappush(self._queue, (now_s + f.delay_in_s, next(self._seq), "in", data))

    def _flush_queue(self, now_s: float) -> None:
        while self._queue and self._queue[0][0] <= now_s:
            _, _, direction, data = heapq.heappop(self._queue)
            link_down = self.faults.link_down(now_s) or now_s < self._silent_until_s
            if link_down:
                continue
            if direction == "out":
                try:
                    self._sock.sendto(data, self.gcs_address)
                    self.packets_out += 1
                except OSError:
                    pass  # nobody listening yet: UDP to a closed port is simply lost
            else:
                self.packets_in += 1
                self._take(data, now_s)

    def _take(self, data: bytes, now_s: float) -> None:
        """Parse and handle one datagram. Whatever is in it, the vehicle goes on flying."""
        try:
            msgs = self._mav.parse_buffer(data) or []
        except Exception as exc:  # robust parsing should not raise; if it does, drop the datagram
            self._message_error(f"{len(data)}-byte datagram", exc)
            return
        for msg in msgs:
            try:
                self._handle(msg, now_s)
            except Exception as exc:
                # A message the emulator cannot handle is PX4's "unsupported", never a crash.
                self._message_error(str(msg), exc)

    def _message_error(self, what: str, exc: Exception) -> None:
        self._report(f"{self._thread.name}: {exc!r} handling {what[:300]} (it goes on)")

    def _report(self, text: str) -> None:
        self.errors.append(text)
        if self.on_error is None:
            log.error("PX4 emulator: %s", text)
            return
        try:
            self.on_error(text)
        except Exception:  # whoever listens must not take the vehicle down
            log.exception("PX4 emulator: on_error failed")

    def _scripted_faults(self, now_s: float) -> None:
        f, m = self.faults, self.model
        t = now_s - self._started_s
        if self._pending_reboot_s is not None and now_s >= self._pending_reboot_s:
            pos = [m.pos[0], m.pos[1], 0.0]
            self.model = self._new_model(now_s)
            self.model.pos = pos
            self._pending_reboot_s = None
            self.reboots += 1
            self.telemetry.restart()
        if f.reboot_at_s is not None and t >= f.reboot_at_s and not self._rebooted:
            self._rebooted = True
            self.reboot()
        if m.took_off and self._took_off_at_s is None:
            self._took_off_at_s = now_s
        due = (f.mode_change_at_s is not None and t >= f.mode_change_at_s) or (
            f.mode_change_after_takeoff_s is not None
            and self._took_off_at_s is not None
            and now_s - self._took_off_at_s >= f.mode_change_after_takeoff_s
        )
        if due and not self._mode_changed:
            self._mode_changed = True
            m.inject_mode(f.mode_change_to)

    def _periodic(self, now_s: float) -> None:
        m = self.model
        hb_stopped = self.faults.heartbeat_stop_at_s is not None and (
            now_s - self._started_s >= self.faults.heartbeat_stop_at_s
        )
        self.telemetry.periodic(m, now_s, heartbeat=not hb_stopped)
        while m.outbox:
            text = m.outbox.pop(0)
            self._send(self._mav.statustext_encode(text.severity, text.text.encode()), now_s)

    def _handle(self, msg: Any, now_s: float) -> None:
        kind = msg.get_type()
        m = self.model
        if kind == "COMMAND_LONG":
            params = tuple(float(getattr(msg, f"param{i}")) for i in range(1, 8))
            self._command(msg, msg.command, msg.confirmation, params, now_s)
        elif kind == "COMMAND_INT":
            # Like COMMAND_LONG, with x, y as integers (degrees * 1e7 in a global frame).
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
            self._command(msg, msg.command, 0, tuple(float(p) for p in params), now_s)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            m.handle_setpoint(
                target_system=msg.target_system,
                frame=msg.coordinate_frame,
                type_mask=msg.type_mask,
                position=(msg.x, msg.y, msg.z),
                velocity=(msg.vx, msg.vy, msg.vz),
                yaw=msg.yaw,
                now_s=now_s,
            )
        elif kind == "MANUAL_CONTROL":
            m.handle_manual_control(msg.target, now_s)
        elif kind == "HEARTBEAT":
            if msg.get_srcSystem() != self.system_id and (
                msg.type == MavType.GCS or msg.autopilot == MavAutopilot.INVALID
            ):
                m.handle_gcs_heartbeat(now_s)
        else:
            self.services.handle(msg, self.system_id)

    def _command(
        self, msg: Any, command: int, confirmation: int, params: tuple[float, ...], now_s: float
    ) -> None:
        m, f = self.model, self.faults
        if not m.targets_me(msg.target_system, msg.target_component):
            return  # PX4 does not answer a command meant for someone else
        self.commands_seen.append((command, confirmation))
        result: int
        if f.reject_first > self._rejected and (
            not f.reject_commands or command in f.reject_commands
        ):
            self._rejected += 1
            result = MavResult.TEMPORARILY_REJECTED
            m.say(MavSeverity.CRITICAL, "Command temporarily rejected")
        else:
            result = self._execute(command, params, now_s)
        ack = self._mav.command_ack_encode(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        dropped = self._acks_dropped.get(command, 0)
        if dropped < f.ack_lost:
            self._acks_dropped[command] = dropped + 1
        elif not (f.ack_loss and self._rng.random() < f.ack_loss):
            self._send(ack, now_s)
            if f.ack_duplicate:
                self._send(ack, now_s)
        if command == MavCmd.PREFLIGHT_REBOOT_SHUTDOWN and result == MavResult.ACCEPTED:
            self.reboot()

    def _execute(self, command: int, params: tuple[float, ...], now_s: float) -> int:
        """The MAV_RESULT of a command for this vehicle (the model's, or the link's own)."""
        m, t = self.model, self.telemetry
        p1 = params[0]
        if command == MavCmd.SET_MESSAGE_INTERVAL:
            return t.set_interval(int_param(p1, -1), finite_or(params[1], 0.0))
        if command == MavCmd.GET_MESSAGE_INTERVAL:
            msg_id = int_param(p1, -1)
            rate = t.rates_hz.get(msg_id)
            if rate is None:
                return MavResult.DENIED
            interval = -1 if rate <= 0 else int(1e6 / rate)
            self._send(self._mav.message_interval_encode(msg_id, interval), now_s)
            return MavResult.ACCEPTED
        if command == MavCmd.REQUEST_MESSAGE:
            return t.request(m, int_param(p1, -1), now_s)
        if command == MavCmd.REQUEST_AUTOPILOT_CAPABILITIES:
            return t.request(m, MsgId.AUTOPILOT_VERSION, now_s)
        if command == MavCmd.REQUEST_PROTOCOL_VERSION:
            return t.request(m, MsgId.PROTOCOL_VERSION, now_s)
        if command == MavCmd.GET_HOME_POSITION:
            return t.request(m, MsgId.HOME_POSITION, now_s)
        if command == MavCmd.PREFLIGHT_REBOOT_SHUTDOWN:
            reboot = int_param(p1) == 1 and not m.armed
            return MavResult.ACCEPTED if reboot else MavResult.DENIED
        return m.handle_command(command, params, now_s)
