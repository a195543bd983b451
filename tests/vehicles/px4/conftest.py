"""Fixtures of the PX4 dispatcher tests (defined in :mod:`tests.vehicles.px4.rig`)."""

from __future__ import annotations

from tests.vehicles.px4.rig import make_rig, naive_rig

__all__ = ["make_rig", "naive_rig"]
