"""Where a run writes its report and plot: checked before the mission flies, written after.

A mission can take minutes of wall time (hours on PX4), so an output path that cannot be written
is refused before it starts, not discovered when its results would be lost.
"""

from __future__ import annotations

import os
from pathlib import Path

from missionctl.errors import MissionError

__all__ = ["check_output_path", "write_text"]


def check_output_path(path: Path, flag: str, *, suffixes: frozenset[str] | None = None) -> None:
    """Raise :class:`MissionError` naming ``flag`` and ``path`` if the file cannot be written.

    ``suffixes``, when given, are the accepted file suffixes (lower case, without the dot).
    """
    folder = path.parent
    if path.is_dir():
        raise MissionError(f"{flag} {path}: is a folder; name a file")
    if not folder.is_dir():
        raise MissionError(f"{flag} {path}: folder '{folder}' does not exist")
    if not os.access(folder, os.W_OK):
        raise MissionError(f"{flag} {path}: folder '{folder}' is not writable")
    if suffixes is not None and path.suffix.lower().lstrip(".") not in suffixes:
        raise MissionError(
            f"{flag} {path}: unknown format '{path.suffix}' (use one of: "
            + ", ".join(sorted(suffixes))
            + ")"
        )


def write_text(path: Path, text: str, flag: str) -> None:
    """Write a UTF-8 file; an :class:`OSError` becomes a :class:`MissionError` naming it."""
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise MissionError(f"{flag} {path}: cannot write: {exc.strerror or exc}") from None
