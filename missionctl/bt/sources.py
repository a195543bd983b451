"""What ``missionctl synth`` reads: a capability library or a mission, told apart by ``kind``."""

from __future__ import annotations

from pathlib import Path

from missionctl.spec import load_library, load_mission
from missionctl.spec.model import CapabilityLibrary, Mission
from missionctl.spec.schema import check_kind
from missionctl.spec.yamlio import load_document

__all__ = ["load_source"]


def load_source(path: Path) -> CapabilityLibrary | Mission:
    """The validated library or mission in ``path`` (raises ``SpecError``)."""
    kind = check_kind(load_document(path))
    if kind == "Mission":
        return load_mission(path)
    return load_library(path)
