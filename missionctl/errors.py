"""The one exception hierarchy of missionctl.

The library raises these; ``cli.py`` turns them into a message and exit code 1 in one place.
Every message names the offending file, line, field or entity, so that a user knows what to fix.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = [
    "AllocationError",
    "CyclicDependency",
    "DispatchError",
    "InputFileError",
    "JournalError",
    "Location",
    "MapError",
    "MissionError",
    "MissionStopped",
    "MissionctlError",
    "NoPath",
    "OutputPathError",
    "ServerError",
    "SpecError",
    "SynthesisError",
    "TransportError",
    "TreeTooLarge",
    "UnsatisfiableGoal",
]


@dataclass(frozen=True)
class Location:
    """A place in a YAML document: 1-based line and column, and the field path."""

    file: str
    line: int
    column: int
    path: str = ""

    def prefix(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


def _one_line(text: str) -> str:
    return "".join(ch if ch.isprintable() or ch == " " else repr(ch)[1:-1] for ch in text)


class MissionctlError(Exception):
    """Base of every error missionctl raises on bad input or an infeasible request (exit code 1)."""


class SpecError(MissionctlError):
    """A document is malformed, fails its schema, or references something that does not exist.

    ``problems`` holds every problem found, each with its location, so that ``validate`` can report
    them all at once; ``str()`` gives them one per line as ``FILE:LINE:COLUMN: message``.
    """

    def __init__(self, problems: list[tuple[Location, str]]) -> None:
        # One problem, one line: a key or value with a control character must not break the
        # FILE:LINE:COLUMN format that editors and CI annotations parse.
        problems = [(loc, _one_line(msg)) for loc, msg in problems]
        self.problems = problems
        super().__init__("\n".join(f"{loc.prefix()}: {msg}" for loc, msg in problems))

    @classmethod
    def at(cls, location: Location, message: str) -> SpecError:
        return cls([(location, message)])


class InputFileError(MissionctlError):
    """An input path is not a readable regular file (missing, a folder, a pipe, a device), or
    is larger than its limit. ``reason`` is the message without the path."""

    def __init__(self, path: object, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class OutputPathError(MissionctlError):
    """An output path names an input (the mission, a library, the map) or another output."""


class SynthesisError(MissionctlError):
    """Behaviour-tree synthesis cannot build a tree for the requested goal."""


class UnsatisfiableGoal(SynthesisError):
    """No action achieves the goal, or a precondition chain below it cannot be satisfied."""


class TreeTooLarge(SynthesisError):
    """The tree a library gives for a goal is too big to export or run; the message names the
    shared subtree (the diamond) or the chain that makes it so."""


class CyclicDependency(SynthesisError):
    """The capability library's pre/postconditions form a cycle, named as ``A -> B -> A``."""


class MapError(MissionctlError):
    """A map file cannot be read or imported, or an import parameter is wrong."""


class NoPath(MissionctlError):
    """No traversable path joins two points: a point in rock, outside the map, or unreachable."""


class AllocationError(MissionctlError):
    """An allocation request is inconsistent (for example a cost matrix of the wrong shape)."""


class MissionError(MissionctlError):
    """A mission cannot be run as requested (bad fault specification, unknown agent, ...)."""


class MissionStopped(MissionError):
    """A mission that failed in flight and was brought down safely; ``report`` is its report so
    far (marked interrupted), for the caller to write."""

    def __init__(self, message: str, report: Any) -> None:
        super().__init__(message)
        self.report = report


class DispatchError(MissionctlError):
    """A vehicle refused a command, or its link failed, during a real (PX4) mission."""


class UnboundPrimitive(MissionctlError):
    """A tree uses an action or condition that the vehicle backend does not provide."""


class DependencyError(MissionctlError):
    """A library missionctl needs cannot be imported on this machine."""


class ProtocolError(MissionctlError):
    """A message cannot be decoded: malformed bytes, an unknown kind, or another version.

    The receiver logs it, counts it and goes on; one bad message never stops a mission.
    """


class TransportError(MissionctlError):
    """A network transport cannot start: a locator it cannot listen on, a missing mission key,
    a Zenoh configuration it refuses."""


class OperatorError(MissionError):
    """An operator request (add, edit or cancel a task, command an agent) is refused."""


class UnknownEntity(OperatorError):
    """The request names a task or agent the mission does not have."""


class Conflict(OperatorError):
    """The request conflicts with the mission's state: a duplicate id, or a task already started."""


class BadLocation(OperatorError):
    """A task location is in rock, in unknown space, outside the map or above the ceiling.

    ``nearest_free_m`` is the nearest free point, when there is one, for the operator to use.
    """

    def __init__(self, message: str, nearest_free_m: tuple[float, float, float] | None) -> None:
        super().__init__(message)
        self.nearest_free_m = nearest_free_m


class JournalError(MissionctlError):
    """A mission journal cannot be created, read or resumed (wrong file, other mission, ...)."""


class ServerError(MissionctlError):
    """A client command got no answer from ``missionctl serve``, or the server refused it."""
