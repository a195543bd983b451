"""Injectable faults for the emulator, and the YAML/JSON fault file of ``missionctl emulate``.

A fault file looks like this (every key optional; times are emulator seconds since start)::

    seed: 3
    all:                      # applies to every vehicle
      loss_in: 0.05           # fraction of GCS -> vehicle packets dropped
      loss_out: 0.05          # fraction of vehicle -> GCS packets dropped
    vehicles:
      1:                      # by MAVLink system id (instance i has id i + 1)
        delay_out_s: 0.2
        ack_lost: 1           # the first COMMAND_ACK of each command is dropped
        ack_duplicate: true
        reject_first: 2       # the first 2 commands get TEMPORARILY_REJECTED
        reject_commands: [176]
        heartbeat_stop_at_s: 60
        link_loss_s: [30, 40] # no traffic either way; [30, null] never comes back
        reboot_at_s: 90
        mode_change: {after_takeoff_s: 15, to: POSCTL}   # or {at_s: 50, to: AUTO_LOITER}
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from missionctl.errors import InputFileError, MissionError, SpecError
from missionctl.files import input_problem, read_input
from missionctl.mavlink import Px4Mode
from missionctl.spec.numbers import number_problem, show_number
from missionctl.spec.yamlio import MAX_DOCUMENT_BYTES, load_yaml

__all__ = ["FaultPlan", "VehicleFaults", "load_faults", "parse_faults"]


@dataclass(frozen=True)
class VehicleFaults:
    """The faults of one emulated vehicle. The defaults inject nothing."""

    loss_in: float = 0.0
    loss_out: float = 0.0
    delay_in_s: float = 0.0
    delay_out_s: float = 0.0
    ack_lost: int = 0
    """Drop the first ``ack_lost`` COMMAND_ACKs of each command id."""
    ack_loss: float = 0.0
    """Drop each COMMAND_ACK with this probability."""
    ack_duplicate: bool = False
    reject_first: int = 0
    """Answer the first ``reject_first`` matching commands with TEMPORARILY_REJECTED."""
    reject_commands: tuple[int, ...] = ()
    """MAV_CMD ids ``reject_first`` applies to; empty means every command."""
    heartbeat_stop_at_s: float | None = None
    link_loss_s: tuple[float, float | None] | None = None
    reboot_at_s: float | None = None
    mode_change_at_s: float | None = None
    mode_change_after_takeoff_s: float | None = None
    mode_change_to: Px4Mode = Px4Mode.POSCTL

    def link_down(self, now_s: float) -> bool:
        """True while a scripted link loss (or a stopped heartbeat) silences the vehicle."""
        if self.link_loss_s is None:
            return False
        start, end = self.link_loss_s
        return now_s >= start and (end is None or now_s < end)


@dataclass(frozen=True)
class FaultPlan:
    """Faults for a fleet: ``all`` for every vehicle, overridden per system id."""

    all: VehicleFaults = field(default_factory=VehicleFaults)
    vehicles: dict[int, VehicleFaults] = field(default_factory=dict)
    seed: int = 0

    def for_vehicle(self, system_id: int) -> VehicleFaults:
        return self.vehicles.get(system_id, self.all)


_PROBABILITIES = ("loss_in", "loss_out", "ack_loss")
#: Bounds of the counts and command ids a fault file gives (MAV_CMD is a uint16).
_MAX_COUNT = 1_000_000
_MAX_COMMAND = 65_535
_KEYS = {f.name for f in fields(VehicleFaults)} - {
    "mode_change_at_s",
    "mode_change_after_takeoff_s",
    "mode_change_to",
}


def _vehicle_faults(raw: object, base: VehicleFaults, where: str) -> VehicleFaults:
    if not isinstance(raw, dict):
        raise MissionError(f"{where}: expected a mapping of fault names, got {raw!r}")
    changes: dict[str, Any] = {}
    for key, value in raw.items():
        here = f"{where}.{key}"
        if key == "mode_change":
            changes.update(_mode_change(value, here))
        elif key not in _KEYS:
            known = ", ".join(sorted([*_KEYS, "mode_change"]))
            raise MissionError(f"{here}: unknown fault '{key}' (known: {known})")
        elif key in _PROBABILITIES:
            # YAML's true is a Python int: a boolean must not pass for the probability 1.
            if not _is_number(value) or not 0.0 <= value <= 1.0:
                raise MissionError(f"{here}: must be a probability in [0, 1], got {value!r}")
            changes[key] = float(value)
        elif key in ("ack_lost", "reject_first"):
            if not _is_integer(value) or not 0 <= value <= _MAX_COUNT:
                raise MissionError(
                    f"{here}: must be a count from 0 to {_MAX_COUNT:,}, got {_shown(value)}"
                )
            changes[key] = value
        elif key == "ack_duplicate":
            if not isinstance(value, bool):  # bool("no") is True: only true or false
                raise MissionError(f"{here}: must be true or false, got {value!r}")
            changes[key] = value
        elif key == "reject_commands":
            if not isinstance(value, list) or not all(
                _is_integer(v) and 0 <= v <= _MAX_COMMAND for v in value
            ):
                raise MissionError(
                    f"{here}: must be a list of MAV_CMD ids (0 to {_MAX_COMMAND}), "
                    f"got {_shown(value)}"
                )
            changes[key] = tuple(value)
        elif key == "link_loss_s":
            ok = isinstance(value, list) and len(value) == 2 and _is_number(value[0])
            if not ok or not (value[1] is None or _is_number(value[1])):
                raise MissionError(f"{here}: must be [start_s, end_s or null], got {value!r}")
            start = _seconds(value[0], here)
            changes[key] = (start, None if value[1] is None else _seconds(value[1], here))
        else:
            changes[key] = _seconds(value, here)
    return replace(base, **changes)


def _mode_change(value: object, where: str) -> dict[str, Any]:
    if not isinstance(value, dict) or not ({"at_s", "after_takeoff_s"} & set(value)):
        raise MissionError(f"{where}: expected {{at_s: S or after_takeoff_s: S, to: MODE}}")
    unknown = sorted(map(str, set(value) - {"at_s", "after_takeoff_s", "to"}))
    if unknown:
        raise MissionError(
            f"{where}: unknown key '{unknown[0]}' (known: after_takeoff_s, at_s, to)"
        )
    to = value.get("to", "POSCTL")
    try:
        mode = Px4Mode[str(to)]
    except KeyError:
        names = ", ".join(m.name for m in Px4Mode)
        raise MissionError(f"{where}.to: unknown PX4 mode '{to}' (known: {names})") from None
    out: dict[str, Any] = {"mode_change_to": mode}
    for key, name in (
        ("at_s", "mode_change_at_s"),
        ("after_takeoff_s", "mode_change_after_takeoff_s"),
    ):
        if key in value:
            out[name] = _seconds(value[key], f"{where}.{key}")
    return out


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_integer(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _shown(value: object) -> str:
    """A value as a message shows it: a number by :func:`show_number` (a 400-digit integer by
    its length), anything else by its repr, cut short."""
    if _is_number(value):
        return show_number(value)  # type: ignore[arg-type]
    text = repr(value)
    return text if len(text) <= 80 else f"{text[:77]}..."


def _system_id(key: object, where: str) -> int:
    """A key of ``vehicles``: a MAVLink system id, 1 to 255, written as a number or a string of
    digits (JSON keys are strings); not a boolean, a float or a negative number."""
    sysid: int | None = None
    if _is_integer(key):
        sysid = key  # type: ignore[assignment]
    elif isinstance(key, str) and key.isascii() and key.isdigit() and len(key) <= 3:
        sysid = int(key)
    if sysid is None or not 1 <= sysid <= 255:
        raise MissionError(f"{where}: expected a system id (1 to 255), got {_shown(key)}")
    return sysid


def _seconds(value: object, where: str) -> float:
    """A time or delay [s]: a number >= 0 under the rule of every mission time (finite, at
    most :data:`~missionctl.spec.numbers.MAX_BY_UNIT` for ``_s``)."""
    if not isinstance(value, int | float) or isinstance(value, bool) or value < 0:
        raise MissionError(f"{where}: must be a number of seconds >= 0, got {value!r}")
    problem = number_problem("delay_s", value)
    if problem is not None:
        raise MissionError(f"{where}: {problem}")
    return float(value)


def parse_faults(data: object, source: str = "<faults>") -> FaultPlan:
    """Build a :class:`FaultPlan` from a parsed document; errors name ``source`` and the key."""
    if data is None:
        return FaultPlan()
    if not isinstance(data, dict):
        raise MissionError(f"{source}: a fault file is a mapping with 'all' and/or 'vehicles'")
    unknown = set(data) - {"all", "vehicles", "seed"}
    if unknown:
        raise MissionError(f"{source}: unknown top-level key(s) {sorted(unknown)}")
    base = _vehicle_faults(data.get("all", {}), VehicleFaults(), f"{source}: all")
    vehicles: dict[int, VehicleFaults] = {}
    raw_vehicles = data.get("vehicles", {}) or {}
    if not isinstance(raw_vehicles, dict):
        raise MissionError(f"{source}: vehicles must map system ids to faults")
    for key, raw in raw_vehicles.items():
        sysid = _system_id(key, f"{source}: vehicles.{key}")
        if sysid in vehicles:  # 1 and "1" in one JSON file
            raise MissionError(f"{source}: vehicles.{key}: system id {sysid} is given twice")
        vehicles[sysid] = _vehicle_faults(raw, base, f"{source}: vehicles.{key}")
    seed = data.get("seed", 0)
    if not _is_integer(seed) or number_problem("seed", seed) is not None or seed < 0:
        raise MissionError(
            f"{source}: seed must be an integer from 0 to {2**32 - 1}, got {_shown(seed)}"
        )
    return FaultPlan(all=base, vehicles=vehicles, seed=seed)


def load_faults(path: Path) -> FaultPlan:
    """Read a YAML or JSON fault file (a regular file, under the limits of any document)."""
    path = Path(path)
    problem = input_problem(path)
    if problem is not None:
        raise MissionError(f"{path}: cannot read fault file ({problem})")
    if path.suffix != ".json":
        try:
            data = load_yaml(path)
        except SpecError as exc:
            raise MissionError(f"{exc} (in a fault file)") from None
        return parse_faults(data, str(path))
    try:
        text = read_input(path, max_bytes=MAX_DOCUMENT_BYTES).decode("utf-8")
    except InputFileError as exc:
        raise MissionError(f"{path}: cannot read fault file ({exc.reason})") from None
    except UnicodeDecodeError:
        raise MissionError(f"{path}: cannot read fault file (not valid UTF-8)") from None
    try:
        data = json.loads(text, parse_constant=_no_constant)
    except (json.JSONDecodeError, ValueError, RecursionError) as exc:
        reason = "nested too deeply" if isinstance(exc, RecursionError) else str(exc)
        raise MissionError(f"{path}: not valid JSON: {reason}") from None
    return parse_faults(data, str(path))


def _no_constant(name: str) -> object:
    # json.loads takes NaN, Infinity and -Infinity, which are not JSON and are no fault value.
    raise ValueError(f"{name} is not a number")
