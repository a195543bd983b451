"""``Outcome``: what one call of an action primitive reports; a leaf that imports nothing.

Both the behaviour-tree runtime (:mod:`missionctl.bt`) and the vehicle backends
(:mod:`missionctl.vehicles`) speak it, so neither needs the other for it, as py_trees keeps its
``Status`` in ``common.py``.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["Outcome"]


class Outcome(Enum):
    """What one call of an action primitive reports."""

    RUNNING = "running"
    """Started or in progress: call again on the next tick."""
    SUCCESS = "success"
    """Done; its postconditions should now hold."""
    FAILURE = "failure"
    """Refused or failed; the tree falls back."""
