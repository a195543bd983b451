"""The emulated vehicle's failsafes: offboard loss, data-link loss, the end of a takeoff.

:class:`Failsafes` is the part of :class:`missionctl.emulator.vehicle.VehicleModel` that reacts
when something stops: it asks :mod:`missionctl.emulator.commander` which mode PX4 would fall
back to, and enters it. Offboard loss (no setpoint for COM_OF_LOSS_T) holds for COM_FAIL_ACT_T
where Hold can run (back to OFFBOARD if the setpoints return), then takes COM_OBL_RC_ACT; without
a global position Hold cannot run, and the action comes at once. A silent GCS for COM_DL_LOSS_T
takes NAV_DLL_ACT (a landing is left to finish).
"""

from __future__ import annotations

from dataclasses import dataclass

from missionctl.emulator import commander
from missionctl.emulator.commander import MODE_NAMES, Sensors
from missionctl.emulator.params import DataLinkLossAction, Px4Params
from missionctl.mavlink import MavSeverity, Px4Mode

__all__ = ["Failsafes", "PendingFailsafe"]

_CRITICAL, _INFO = MavSeverity.CRITICAL, MavSeverity.INFO


@dataclass
class PendingFailsafe:
    """An offboard loss seen: Hold until ``action_at_s``, then the COM_OBL_RC_ACT action."""

    lost_at_s: float
    action_at_s: float


class Failsafes:
    """PX4's failsafe reactions (mixed into :class:`VehicleModel`)."""

    params: Px4Params
    mode: Px4Mode
    armed: bool
    home: tuple[float, float, float, float] | None
    failsafe: PendingFailsafe | None
    data_link_lost: bool
    last_gcs_heartbeat_s: float | None

    def say(self, severity: int, text: str) -> None: ...
    def sensors(self, now_s: float) -> Sensors:
        raise NotImplementedError

    def lpos_valid(self, now_s: float) -> bool:
        raise NotImplementedError

    def _enter(self, mode: Px4Mode) -> None: ...
    def _set_home(self) -> None: ...
    def _do_disarm(self, text: str) -> None: ...

    def _failsafe_to(self, mode: Px4Mode | None, cause: str) -> None:
        """Take a failsafe action: fly ``mode``, or (None) cut the motors."""
        if mode is None:
            self._do_disarm(f"Failsafe: {cause}, disarming")
            return
        self._enter(mode)
        self.say(_CRITICAL, f"Failsafe: {cause}, {MODE_NAMES.get(mode, mode.name)}")

    def takeoff_done(self, now_s: float) -> None:
        """TAKEOFF reached its height: PX4 goes to Hold, which without GPS falls back to Land."""
        hold = commander.fallback(Px4Mode.AUTO_LOITER, self.sensors(now_s))
        self._enter(hold)
        if hold is not Px4Mode.AUTO_LOITER:
            self.say(_CRITICAL, "Failsafe: Hold not available, Land")

    def _auto_home(self, now_s: float) -> None:
        if self.home is None and self.lpos_valid(now_s):
            self._set_home()  # PX4 sets a home once the estimator has a position

    def check_failsafes(self, now_s: float) -> None:
        self._auto_home(now_s)
        self._check_offboard(now_s)
        self._check_data_link(now_s)

    def _check_offboard(self, now_s: float) -> None:
        p = self.params
        s = self.sensors(now_s)
        if self.failsafe is not None:
            if s.offboard_signal and now_s < self.failsafe.action_at_s:
                self.failsafe = None
                self.mode = Px4Mode.OFFBOARD
                self.say(_INFO, "Offboard signal regained")
            elif now_s >= self.failsafe.action_at_s:
                self.failsafe = None
                self._failsafe_to(commander.offboard_loss_mode(p.com_obl_rc_act, s), "no offboard")
            return
        if self.mode is not Px4Mode.OFFBOARD or s.offboard_signal:
            return
        if not self.armed:
            self._enter(Px4Mode.AUTO_LOITER)
            return
        if commander.can_run(Px4Mode.AUTO_LOITER, s) and p.com_fail_act_t_s > 0:
            self._enter(Px4Mode.AUTO_LOITER)
            self.failsafe = PendingFailsafe(now_s, now_s + p.com_fail_act_t_s)
            self.say(_CRITICAL, "Failsafe: offboard signal lost, holding")
            return
        # Hold cannot run without a global position: PX4 skips the delay and acts at once.
        self._failsafe_to(commander.offboard_loss_mode(p.com_obl_rc_act, s), "no offboard")

    def _check_data_link(self, now_s: float) -> None:
        p, last = self.params, self.last_gcs_heartbeat_s
        if last is None or self.data_link_lost or now_s - last <= p.com_dl_loss_t_s:
            return
        self.data_link_lost = True
        if p.nav_dll_act is DataLinkLossAction.DISABLED or not self.armed:
            return
        if self.mode is Px4Mode.AUTO_LAND:
            return  # PX4 lets a landing finish
        self._failsafe_to(
            commander.data_link_loss_mode(p.nav_dll_act, self.sensors(now_s)), "no GCS link"
        )
