"""PX4's commander rules: which modes can run, where arming is refused, how failsafes fall back.

After PX4 v1.14 (``src/modules/commander``): ``ModeUtil/mode_requirements.cpp`` says what each
mode needs, ``HealthAndArmingChecks/checks/modeCheck.cpp`` refuses arming in a mode whose needs
are not met (and in modes that prevent arming, such as Return and Land), and
``failsafe/failsafe.cpp`` with ``framework.cpp`` chooses the failsafe action: the offboard-loss
action of COM_OBL_RC_ACT goes Position -> Altitude -> Stabilized while those can run, then
Return; an action whose mode cannot run falls to the next (Hold -> Return -> Land -> Descend);
and the COM_FAIL_ACT_T hold before the action is skipped where Hold cannot run. A GPS-denied
vehicle has no global position, so Hold, Return and Mission never run: every failsafe lands.
"""

from __future__ import annotations

from dataclasses import dataclass

from missionctl.emulator.params import DataLinkLossAction, OffboardLossAction
from missionctl.mavlink import Px4Mode

__all__ = [
    "MODE_NAMES",
    "PREVENTS_ARMING",
    "Sensors",
    "arming_refusal",
    "can_run",
    "data_link_loss_mode",
    "fallback",
    "missing_for",
    "offboard_loss_mode",
]


@dataclass(frozen=True)
class Sensors:
    """What the estimator and the links provide right now."""

    local_position: bool
    global_position: bool
    home: bool
    manual_control: bool
    offboard_signal: bool


#: PX4's names of the modes, as its messages say them.
MODE_NAMES = {
    Px4Mode.MANUAL: "Manual",
    Px4Mode.ALTCTL: "Altitude",
    Px4Mode.POSCTL: "Position",
    Px4Mode.AUTO_TAKEOFF: "Takeoff",
    Px4Mode.AUTO_LOITER: "Hold",
    Px4Mode.AUTO_MISSION: "Mission",
    Px4Mode.AUTO_RTL: "Return",
    Px4Mode.AUTO_LAND: "Land",
    Px4Mode.OFFBOARD: "Offboard",
    Px4Mode.STABILIZED: "Stabilized",
    Px4Mode.ACRO: "Acro",
}

_MANUAL = {Px4Mode.MANUAL, Px4Mode.ALTCTL, Px4Mode.POSCTL, Px4Mode.ACRO, Px4Mode.STABILIZED}
_LOCAL = {
    Px4Mode.POSCTL,
    Px4Mode.ALTCTL,
    Px4Mode.AUTO_TAKEOFF,
    Px4Mode.AUTO_LAND,
    Px4Mode.AUTO_LOITER,
    Px4Mode.AUTO_RTL,
    Px4Mode.AUTO_MISSION,
}
_GLOBAL = {Px4Mode.AUTO_LOITER, Px4Mode.AUTO_RTL, Px4Mode.AUTO_MISSION}
#: Modes PX4 never arms in ("Mode not suitable for arming").
PREVENTS_ARMING = frozenset({Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND})


def missing_for(mode: Px4Mode, s: Sensors) -> str | None:
    """What ``mode`` needs and lacks, in PX4's words, or None if it can run."""
    if mode in _MANUAL and not s.manual_control:
        return "No manual control input"
    if mode in _LOCAL and not s.local_position:
        return "No valid local position estimate"
    if mode in _GLOBAL and not s.global_position:
        return "No valid global position estimate"
    if mode is Px4Mode.AUTO_RTL and not s.home:
        return "Home position not set"
    if mode is Px4Mode.AUTO_MISSION:
        return "No mission available"  # the emulator's mission is always empty
    if mode is Px4Mode.OFFBOARD and not s.offboard_signal:
        return "No offboard signal"
    return None


def can_run(mode: Px4Mode, s: Sensors) -> bool:
    return missing_for(mode, s) is None


def arming_refusal(mode: Px4Mode, s: Sensors) -> str | None:
    """Why PX4 refuses to arm in ``mode``, or None."""
    if mode in PREVENTS_ARMING:
        return "Mode not suitable for arming"
    return missing_for(mode, s)


def fallback(mode: Px4Mode, s: Sensors) -> Px4Mode:
    """``mode``, or the first of Hold -> Return -> Land after it that can run.

    With no local position even Land cannot run and PX4 descends blind (Descend), which its
    heartbeat reports as AUTO_LAND too.
    """
    chain = [Px4Mode.AUTO_LOITER, Px4Mode.AUTO_RTL, Px4Mode.AUTO_LAND]
    if mode not in chain:
        return mode
    for candidate in chain[chain.index(mode) :]:
        if can_run(candidate, s):
            return candidate
    return Px4Mode.AUTO_LAND


def offboard_loss_mode(action: OffboardLossAction, s: Sensors) -> Px4Mode | None:
    """The mode PX4 flies after an offboard loss (None: disarm or terminate)."""
    if action in (OffboardLossAction.DISARM, OffboardLossAction.TERMINATE):
        return None
    direct = {
        OffboardLossAction.RETURN: Px4Mode.AUTO_RTL,
        OffboardLossAction.LAND: Px4Mode.AUTO_LAND,
        OffboardLossAction.HOLD: Px4Mode.AUTO_LOITER,
    }
    if action in direct:
        return fallback(direct[action], s)
    # Position -> Altitude -> Stabilized, each needing manual control; then Return.
    for mode in (Px4Mode.POSCTL, Px4Mode.ALTCTL, Px4Mode.STABILIZED)[
        (
            OffboardLossAction.POSITION,
            OffboardLossAction.ALTITUDE,
            OffboardLossAction.STABILIZED,
        ).index(action) :
    ]:
        if can_run(mode, s):
            return mode
    return fallback(Px4Mode.AUTO_RTL, s)


def data_link_loss_mode(action: DataLinkLossAction, s: Sensors) -> Px4Mode | None:
    """The mode PX4 flies after a GCS data-link loss (None: disarm or terminate)."""
    mode = {
        DataLinkLossAction.HOLD: Px4Mode.AUTO_LOITER,
        DataLinkLossAction.RETURN: Px4Mode.AUTO_RTL,
        DataLinkLossAction.LAND: Px4Mode.AUTO_LAND,
    }.get(action)
    return None if mode is None else fallback(mode, s)
