"""The one rule for every number missionctl reads: finite, and within the bound of its unit.

A number's field name carries its unit (``_s``, ``_m``, ``_mps``, ``_hz``), and the unit gives its
bound. The schemas write these bounds as ``maximum`` (a test keeps them equal to this table),
:func:`~missionctl.spec.schema.validate_schema` refuses NaN and infinities anywhere in a document
(JSON Schema's range checks let NaN through), and the command-line flags and fault files that
give the same quantities check them with :func:`number_problem`. So ``validate`` and the flags
refuse the same values, and ``run`` never meets a NaN, an infinity or an integer too large for a
float.
"""

from __future__ import annotations

import math

__all__ = ["MAX_BY_NAME", "MAX_BY_UNIT", "max_for", "number_problem", "show_number"]

#: Bound of each unit, by field-name suffix.
MAX_BY_UNIT: dict[str, float] = {
    # Mission times, durations and timeouts: 1,000,000 s is 11.6 days.
    "_s": 1_000_000.0,
    # The same in milliseconds (planning budgets).
    "_ms": 1_000_000_000.0,
    # Coordinates (either sign), lengths, radii and resolutions: 100 km.
    "_m": 100_000.0,
    # Speeds of a multirotor.
    "_mps": 100.0,
    # The auction's round rate: a round every 0.1 s of mission time at most (the reference runs
    # 0.2 Hz; rounds faster than the simulation step would only be counted, not held).
    "_hz": 10.0,
}
#: Bound of the fields whose names carry no unit.
MAX_BY_NAME: dict[str, float] = {
    "cost": 1e9,
    "cost_scale": 1e9,
    "unknown_cost": 1e9,
    "distance_cost": 1e9,
    "priority": 1e9,
    "priority_weight": 1e9,
    "seed": 2**32 - 1,  # numpy's generators take 32-bit seeds
    "k_nearest": 100_000,
    "gap_voxels": 1_000,
    "system_id": 255,
}


def max_for(field: str) -> float | None:
    """The bound of a field by its name, or None for a field this table does not know."""
    if field in MAX_BY_NAME:
        return MAX_BY_NAME[field]
    return next((bound for unit, bound in MAX_BY_UNIT.items() if field.endswith(unit)), None)


def show_number(value: float | int) -> str:
    """A number as a message shows it: YAML's spelling of NaN and infinities, and a long
    integer by its length (a 400-digit integer would fill the terminal)."""
    if isinstance(value, float) and not math.isfinite(value):
        return ".nan" if math.isnan(value) else (".inf" if value > 0 else "-.inf")
    if isinstance(value, float):
        text = str(int(value)) if value.is_integer() and abs(value) < 1e15 else f"{value:g}"
    else:
        text = str(value)
    return f"an integer of {len(text)} digits" if len(text) > 24 else text


def number_problem(field: str, value: float | int) -> str | None:
    """Why ``value`` cannot be the value of ``field`` (``fail_at_s``, ``location_m``, ...):
    not finite, or past its unit's bound in either sign. None when it can."""
    if isinstance(value, float) and not math.isfinite(value):
        return f"must be a finite number, got {show_number(value)}"
    bound = max_for(field)
    if bound is not None and abs(value) > bound:
        return f"must be at most {show_number(bound)} in size, got {show_number(value)}"
    return None
