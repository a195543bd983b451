"""The typed model of missionctl documents, YAML loading with marks, and validation."""

from missionctl.spec.loader import ValidationReport, load_library, load_mission, validate_paths
from missionctl.spec.model import (
    Action,
    Agent,
    AuctionSettings,
    CapabilityLibrary,
    CommsNode,
    ConditionDecl,
    DefaultBehaviour,
    Fault,
    GeneratorSpec,
    MapSpec,
    Mission,
    RiskParams,
    StopSettings,
    Task,
    Vec3,
    primitive_name,
)

__all__ = [
    "Action",
    "Agent",
    "AuctionSettings",
    "CapabilityLibrary",
    "CommsNode",
    "ConditionDecl",
    "DefaultBehaviour",
    "Fault",
    "GeneratorSpec",
    "MapSpec",
    "Mission",
    "RiskParams",
    "StopSettings",
    "Task",
    "ValidationReport",
    "Vec3",
    "load_library",
    "load_mission",
    "primitive_name",
    "validate_paths",
]
