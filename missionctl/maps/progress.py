"""The progress callback that long map jobs (import, labelling, planner set-up) report to."""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["Report", "noop"]

#: Called with a stage description and the fraction [0, 1] of that stage done. Each stage runs
#: from 0 to 1 on its own, so a progress bar fills once per stage.
Report = Callable[[str, float], None]


def noop(stage: str, fraction: float) -> None:
    """Progress goes nowhere unless the caller asks for it."""
