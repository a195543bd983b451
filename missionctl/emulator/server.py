"""One emulated PX4 on UDP: MAVLink in and out at PX4's rates, with injected faults.

Port arrangement, as PX4 SITL's offboard link (``mavlink start -u 14580+i -o 14540+i``): the vehicle
binds its own port (14580+i, or any free port) and *sends* to the GCS port 14540+i on loopback. The
dispatcher binds that port with ``udpin:127.0.0.1:14540+i`` and answers to whoever talks to it, as
pymavlink's ``udpin`` does, so both sides work with no further configuration.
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
from missionctl.emulator.vehicle import Px4Params, VehicleModel
from missionctl.mavlink import (
    LandedState,
    MavAutopilot,
    MavCmd,
    MavModeFlag,
    MavResult,
    MavState,
    MavType,
    MsgId,
    ScaledClock,
    custom_mode_word,
)
from missionctl.mavlink.codec import common

__all__ = ["VehicleServer"]

log = logging.getLogger("missionctl.emulator")
#: Errors kept per vehicle (the newest; a flood of bad messages must not grow memory).
_ERRORS_KEPT = 100

_MSG_LPN, _MSG_ESS, _MSG_HOME = (
    MsgId.LOCAL_POSITION_NED,
    MsgId.EXTENDED_SYS_STATE,
    MsgId.HOME_POSITION,
)
_BASE_CUSTOM, _BASE_ARMED = MavModeFlag.CUSTOM_MODE_ENABLED, MavModeFlag.SAFETY_ARMED
_REBOOT_SILENCE_S = 3.0
_DEFAULT_RATES_HZ: dict[int, float] = {_MSG_LPN: 30.0, _MSG_ESS: 5.0, _MSG_HOME: 0.5}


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
    ) -> None:
        self.on_error = on_error
        """Called at once (on the vehicle's thread) with each error; default: logged."""
        self.system_id = system_id
        self.spawn_enu_m = spawn_enu_m
        self.gcs_address = gcs_address
        self.clock = clock
        self.params = params or Px4Params()
        self.faults = faults or VehicleFaults()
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
        self._rates_hz: dict[object, float] = {
            "heartbeat": 1.0,
            _MSG_LPN: 30.0,
            _MSG_ESS: 5.0,
            _MSG_HOME: 0.5,
        }
        self._next_send: dict[Any, float] = {}
        self._acks_dropped: dict[int, int] = {}
        self._rejected = 0
        self._silent_until_s = -math.inf
        self._pending_reboot_s: float | None = None
        self._took_off_at_s: float | None = None
        self._mode_changed = False
        self._rebooted = False
        self.packets_in = self.packets_out = 0
        self.error: str | None = None
        """Why the emulator thread stopped on an exception, if it did."""
        self.errors: collections.deque[str] = collections.deque(maxlen=_ERRORS_KEPT)
        """Every error so far: messages it could not handle (it goes on) and a crash (it stops)."""
        #: (MavCmd, confirmation) of every command addressed to this vehicle, in order.
        self.commands_seen: list[tuple[int, int]] = []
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

    def reboot(self) -> None:
        """Go silent for a few seconds, then come back freshly booted (disarmed, no position)."""
        with self._lock:
            now = self.clock.now_s()
            self._silent_until_s = now + _REBOOT_SILENCE_S
            self._pending_reboot_s = now + _REBOOT_SILENCE_S

    # -- internals ------------------------------------------------------------------------------
    def _codec(self) -> Any:
        mav = common().MAVLink(_Sink(), srcSystem=self.system_id, srcComponent=1)
        mav.robust_parsing = True
        if self._signing_key is not None:
            mav.signing.secret_key = self._signing_key
            mav.signing.sign_outgoing = True
            mav.signing.link_id = 0
            mav.signing.timestamp = int((time.time() - 1420070400) * 100000)
        return mav

    def _new_model(self, now_s: float) -> VehicleModel:
        return VehicleModel(
            system_id=self.system_id,
            boot_s=now_s,
            params=self.params,
            seed=self._seed + self.system_id,
            obstacle=self._obstacle,
        )

    def _send(self, msg: Any, now_s: float) -> None:
        self._mav.send(msg)
        data = self._mav.file.data
        f = self.faults
        if f.loss_out and self._rng.random() < f.loss_out:
            return
        heapq.heappush(self._queue, (now_s + f.delay_out_s, next(self._seq), "out", data))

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
                now = self.clock.now_s()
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
        wake = self.model.now_s + self.params.dt_s
        if self._next_send:
            wake = min(wake, *self._next_send.values())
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
                self._message_error(repr(msg), exc)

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
            self._next_send.clear()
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

    def _due(self, key: Any, now_s: float) -> bool:
        rate = self._rates_hz.get(key, 0.0)
        if rate <= 0:
            return False
        nxt = self._next_send.get(key)
        if nxt is None or now_s >= nxt:
            # Keep the phase, but never burst to catch up after a stall.
            base = now_s if nxt is None or now_s - nxt > 1.0 / rate else nxt
            self._next_send[key] = base + 1.0 / rate
            return True
        return False

    def _periodic(self, now_s: float) -> None:
        mav, m = self._mav, self.model
        hb_stopped = self.faults.heartbeat_stop_at_s is not None and (
            now_s - self._started_s >= self.faults.heartbeat_stop_at_s
        )
        if self._due("heartbeat", now_s) and not hb_stopped:
            base = _BASE_CUSTOM | (_BASE_ARMED if m.armed else 0)
            status = (
                MavState.CRITICAL
                if m.failsafe
                else (MavState.ACTIVE if m.armed else MavState.STANDBY)
            )
            self._send(
                mav.heartbeat_encode(
                    MavType.QUADROTOR, MavAutopilot.PX4, base, custom_mode_word(m.mode), status
                ),
                now_s,
            )
        valid = m.lpos_valid(now_s)
        if valid and self._due(_MSG_LPN, now_s):
            x, y, z, vx, vy, vz = m.reported_position()
            self._send(
                mav.local_position_ned_encode(m.time_boot_ms(now_s), x, y, z, vx, vy, vz), now_s
            )
        if self._due(_MSG_ESS, now_s):
            landed = m.landed_state if valid else LandedState.UNDEFINED
            self._send(mav.extended_sys_state_encode(0, landed), now_s)
        if valid and m.home is None:
            # PX4 sets a home once the estimator has a position.
            m.home = (*m.pos, m.yaw)  # type: ignore[assignment]
            m.wants_home_sent = True
        if m.home is not None and (self._due(_MSG_HOME, now_s) or m.wants_home_sent):
            m.wants_home_sent = False
            hx, hy, hz, hyaw = m.home
            q = [math.cos(hyaw / 2), 0.0, 0.0, math.sin(hyaw / 2)]
            self._send(
                mav.home_position_encode(0, 0, 0, hx, hy, hz, q, 0.0, 0.0, 0.0, int(now_s * 1e6)),
                now_s,
            )
        while m.outbox:
            text = m.outbox.pop(0)
            self._send(mav.statustext_encode(text.severity, text.text.encode()), now_s)

    def _handle(self, msg: Any, now_s: float) -> None:
        kind = msg.get_type()
        if kind == "COMMAND_LONG":
            self._command(msg, now_s)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            self.model.handle_setpoint(
                target_system=msg.target_system,
                frame=msg.coordinate_frame,
                type_mask=msg.type_mask,
                position=(msg.x, msg.y, msg.z),
                velocity=(msg.vx, msg.vy, msg.vz),
                yaw=msg.yaw,
                now_s=now_s,
            )

    def _command(self, msg: Any, now_s: float) -> None:
        m, f = self.model, self.faults
        if not m.targets_me(msg.target_system, msg.target_component):
            return  # PX4 does not answer a command meant for someone else
        self.commands_seen.append((msg.command, msg.confirmation))
        params = (
            msg.param1,
            msg.param2,
            msg.param3,
            msg.param4,
            msg.param5,
            msg.param6,
            msg.param7,
        )
        result: int
        if f.reject_first > self._rejected and (
            not f.reject_commands or msg.command in f.reject_commands
        ):
            self._rejected += 1
            result = MavResult.TEMPORARILY_REJECTED
            m.say(2, "Command temporarily rejected")
        elif msg.command == MavCmd.SET_MESSAGE_INTERVAL:
            result = self._set_interval(int(params[0]), params[1])
        elif msg.command == MavCmd.PREFLIGHT_REBOOT_SHUTDOWN:
            reboot = int(params[0]) == 1 and not m.armed
            result = MavResult.ACCEPTED if reboot else MavResult.DENIED
        else:
            result = m.handle_command(msg.command, params, now_s)
        ack = self._mav.command_ack_encode(
            msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )
        dropped = self._acks_dropped.get(msg.command, 0)
        if dropped < f.ack_lost:
            self._acks_dropped[msg.command] = dropped + 1
        elif not (f.ack_loss and self._rng.random() < f.ack_loss):
            self._send(ack, now_s)
            if f.ack_duplicate:
                self._send(ack, now_s)
        if msg.command == MavCmd.PREFLIGHT_REBOOT_SHUTDOWN and result == MavResult.ACCEPTED:
            self.reboot()

    def _set_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in (_MSG_LPN, _MSG_ESS, _MSG_HOME):
            return MavResult.DENIED
        self._rates_hz[msg_id] = (
            0.0
            if interval_us < 0
            else (_DEFAULT_RATES_HZ[msg_id] if interval_us == 0 else 1e6 / interval_us)
        )
        self._next_send.pop(msg_id, None)
        return MavResult.ACCEPTED
