"""Where a run writes its report and plot: checked before the mission flies, written after.

A mission can take minutes of wall time (hours on PX4), so an output path that cannot be written
is refused before it starts, not discovered when its results would be lost.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from missionctl import files
from missionctl.errors import MissionError
from missionctl.files import write_atomic
from missionctl.mission.result import MissionReport, report_json

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.spec.model import Mission

__all__ = ["check_output_path", "check_outputs", "write_results", "write_text"]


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
    """Write a UTF-8 file, atomically (:func:`missionctl.files.atomic_output`); an
    :class:`OSError` becomes a :class:`MissionError` naming it."""
    try:
        write_atomic(path, text)
    except OSError as exc:
        raise MissionError(f"{flag} {path}: cannot write: {exc.strerror or exc}") from None


def check_outputs(
    *, report: Path | None, plot: Path | None, mission: Mission | None = None
) -> None:
    """Check a run's ``--report`` and ``--plot`` paths (see :func:`check_output_path`): each
    can be written, neither is a file the mission was read from, and they are not one file."""
    files.check_outputs(
        {"--report": report, "--plot": plot}, {} if mission is None else mission.input_files()
    )
    if report is not None:
        check_output_path(report, "--report")
    if plot is not None:
        from missionctl.report.plot import plot_formats

        check_output_path(plot, "--plot", suffixes=plot_formats())


def write_results(
    result: MissionReport,
    grid: VoxelMap,
    *,
    report: Path | None,
    plot: Path | None,
    title: str,
    extent: Literal["mission", "map"] = "mission",
) -> list[Path]:
    """Write the report JSON and the plot of the paths, where asked; the paths written."""
    written: list[Path] = []
    if report is not None:
        write_text(report, report_json(result), "--report")
        written.append(report)
    if plot is not None:
        from missionctl.report.plot import plot_paths

        plot_paths(result, grid, plot, title=title, extent=extent)
        written.append(plot)
    return written
