"""Connect a mission's agents to their PX4s: ``connect_fleet`` and the ``Px4Fleet`` it returns."""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from types import TracebackType

from missionctl.errors import DispatchError, MissionError
from missionctl.mavlink import ScaledClock
from missionctl.mavlink.codec import mission_signing_key
from missionctl.spec.model import Mission
from missionctl.vehicles.px4.backend import Px4Tuning, Px4Vehicle
from missionctl.vehicles.px4.params import WATCHED, failsafe_findings

__all__ = ["Px4Fleet", "connect_fleet", "mission_key"]


def mission_key(mission: Mission) -> bytes | None:
    """The mission's signing key (see :func:`missionctl.mavlink.codec.mission_signing_key`)."""
    where = f"{mission.source}: " if mission.source else ""
    return mission_signing_key(mission.signing_key_env, mission.require_signing, where)


class Px4Fleet(dict[str, Px4Vehicle]):
    """Agent name -> :class:`Px4Vehicle`; closes every link on :meth:`close` or ``with`` exit."""

    def land_all(
        self,
        *,
        timeout_s: float = 120.0,
        hold_s: float = 0.0,
        abandon: threading.Event | None = None,
    ) -> dict[str, str]:
        """A safe stop: every vehicle holds where it is, then lands there; wait for the disarms.

        This is what a mission that is stopped (a signal, a fatal error) does with its drones:
        never leave them to the autopilot's own offboard-loss failsafe, which underground may
        climb into the roof. ``hold_s`` first holds position (the mission's "hold, then land");
        then each vehicle gets NAV_LAND (retried while PX4 refuses it, and after a fault too)
        until it is disarmed on the ground, or ``timeout_s`` (clock seconds) has passed, or
        ``abandon`` is set (a second signal). Returns agent name -> what became of it:
        ``landed`` (disarmed on the ground), or why not.
        """
        result: dict[str, str] = {}
        if not self:
            return result
        clock = next(iter(self.values())).clock
        start = clock.now_s()
        for vehicle in self.values():
            vehicle.hold()
        while True:
            for name, vehicle in self.items():
                if name not in result and vehicle.is_landed() and not vehicle.is_armed():
                    result[name] = "landed"
            pending = [name for name in self if name not in result]
            elapsed = clock.now_s() - start
            if not pending or (abandon is not None and abandon.is_set()) or elapsed > timeout_s:
                break
            if elapsed >= hold_s:
                for name in pending:
                    self[name].land()  # non-blocking; a refusal is tried again next turn
            clock.sleep(0.1)
        for name in self:
            if name not in result:
                why = "abandoned" if abandon is not None and abandon.is_set() else "timed out"
                note = self[name].last_note("land") or self[name].fault() or "still flying"
                result[name] = f"not landed ({why} after {clock.now_s() - start:.0f} s): {note}"
        return result

    def close(self) -> None:
        for vehicle in self.values():
            vehicle.close()

    def __enter__(self) -> Px4Fleet:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def connect_fleet(
    mission: Mission,
    *,
    clock: ScaledClock | None = None,
    time_scale: float = 1.0,
    signing_key: bytes | None = None,
    urls: Mapping[str, str] | None = None,
    system_ids: Mapping[str, int] | None = None,
    tuning: Px4Tuning | None = None,
    ready_timeout_s: float = 30.0,
    wait_ready: bool = True,
    on_warning: Callable[[str], None] | None = None,
    accept_failsafe: bool = False,
) -> Px4Fleet:
    """Open one :class:`Px4Vehicle` per agent and (by default) wait until each is ready to fly.

    The link of an agent is ``urls[name]`` or the agent's ``link:``; its system id is
    ``system_ids[name]``, else the agent's ``system_id``, else, as PX4 SITL numbers instances, its
    index in the mission + 1. Its local NED frame starts at its ``start_m``. The signing key
    defaults to the variable the mission names in ``mavlink.signing_key_env`` (which must then
    be set; else ``$MISSIONCTL_MAVLINK_KEY``, if set; ``mavlink.require_signing`` needs one).
    Raises :class:`MissionError` for an agent without a link or a key the mission needs, and
    :class:`DispatchError` for a vehicle that is not ready within ``ready_timeout_s``.

    Once ready, each vehicle's COM_OF_LOSS_T, COM_OBL_RC_ACT and NAV_DLL_ACT are read, and
    ``on_warning`` hears, by name, every value that makes offboard flight unsafe in a mine. One
    whose failsafe would climb (to RTL_RETURN_ALT, into the roof) or need GPS is a
    :class:`DispatchError` unless ``accept_failsafe``.
    """
    clock = clock or ScaledClock(time_scale)
    key = signing_key if signing_key is not None else mission_key(mission)
    fleet = Px4Fleet()
    try:
        for index, agent in enumerate(mission.agents):
            url = (urls or {}).get(agent.name) or agent.link
            if not url:
                where = f"{mission.source}: " if mission.source else ""
                raise MissionError(
                    f"{where}agents.{agent.name}: no 'link:' URL to reach its PX4 "
                    "(for example udpin:127.0.0.1:14540)"
                )
            fleet[agent.name] = Px4Vehicle(
                agent.name,
                url=url,
                system_id=(system_ids or {}).get(agent.name) or agent.system_id or index + 1,
                origin_enu_m=agent.start_m,
                clock=clock,
                speed_mps=agent.speed_mps,
                vertical_speed_mps=agent.vertical_speed_mps,
                signing_key=key,
                tuning=tuning,
            )
        if wait_ready:
            _wait_all(list(fleet.values()), ready_timeout_s, clock)
            _check_failsafes(list(fleet.values()), clock, on_warning, accept_failsafe)
    except (DispatchError, MissionError):
        fleet.close()
        raise
    return fleet


def _wait_all(vehicles: Sequence[Px4Vehicle], timeout_s: float, clock: ScaledClock) -> None:
    deadline = clock.now_s() + timeout_s
    while True:
        missing = [(v, m) for v in vehicles if (m := v.ready()) is not None]
        if not missing:
            return
        # A dispatcher thread that failed will not recover: say so now, not at the timeout.
        broken = [(v, m) for v, m in missing if v.link.failure is not None]
        if broken or clock.now_s() > deadline:
            lines = "; ".join(
                f"{v.name} (system {v.system_id}, {v.link.url}): {m}"
                for v, m in (broken or missing)
            )
            when = "failed while connecting" if broken else f"not ready after {timeout_s:g} s"
            raise DispatchError(f"vehicles {when}: {lines}")
        clock.sleep(0.05)


def _check_failsafes(
    vehicles: Sequence[Px4Vehicle],
    clock: ScaledClock,
    on_warning: Callable[[str], None] | None,
    accept: bool,
    timeout_s: float = 5.0,
) -> None:
    deadline, next_ask = clock.now_s() + timeout_s, 0.0
    while (pending := [v for v in vehicles if v.params.missing(WATCHED)]) and (
        clock.now_s() < deadline
    ):
        if clock.now_s() >= next_ask:  # PARAM_VALUE may be lost like any packet: ask again
            next_ask = clock.now_s() + 1.0
            for v in pending:
                v.params.request(WATCHED)
        clock.sleep(0.05)
    refused = []
    for v in vehicles:
        values: dict[str, float | None] = {n: v.params.values.get(n) for n in WATCHED}
        for f in failsafe_findings(values):
            value = "" if f.text == "could not be read" else f" = {f.value:g}"
            line = f"{v.name} (system {v.system_id}): {f.param}{value}: {f.text}"
            if on_warning is not None:
                on_warning(line)
            if f.climbs_or_needs_gps:
                refused.append(line)
    if refused and not accept:
        raise DispatchError(
            "refusing to fly: underground, the vehicle's own failsafe would climb or need GPS: "
            + "; ".join(refused)
            + ". Set COM_OBL_RC_ACT to 4 (Land) and NAV_DLL_ACT to 0 (off) or 3 (Land), "
            "or accept the risk with --accept-failsafe"
        )
