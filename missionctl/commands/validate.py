"""``missionctl validate``: check documents against their schemas and cross-references."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._output import emit_json, stderr, stdout


class ValidateFormat(StrEnum):
    text = "text"
    json = "json"
    github = "github"


def validate(
    paths: Annotated[
        list[Path], typer.Argument(help="Mission or capability-library files, or folders of them.")
    ],
    output_format: Annotated[
        ValidateFormat,
        typer.Option("--format", "-f", help="text, json (a list of problems) or github."),
    ] = ValidateFormat.text,
    as_json: Annotated[bool, typer.Option("--json", help="Same as --format json.")] = False,
    no_map: Annotated[
        bool,
        typer.Option(
            "--no-map",
            help="Do not check the agents' starts and the task points against the mission's map.",
        ),
    ] = False,
    no_cache: Annotated[
        bool,
        typer.Option(
            "--no-cache",
            help="Neither read nor write the map cache (a scan's points are then not checked).",
        ),
    ] = False,
) -> None:
    """Check documents against their schemas and cross-references, and missions' points against
    their maps. Exit 1 if any is invalid."""
    from missionctl.maps.cache import MapCache
    from missionctl.maps.pointcheck import validate_with_map
    from missionctl.mission.behaviour import library_problems
    from missionctl.planning.reach import ReachCheck

    if as_json:
        if output_format is ValidateFormat.github:
            raise typer.BadParameter(
                "--json is --format json; give one of them", param_hint="--json"
            )
        output_format = ValidateFormat.json
    report = validate_with_map(
        paths,
        check_map=not no_map,
        cache=not no_cache,
        library_checks=[library_problems],
        reach=ReachCheck(None if no_cache else MapCache.default()),
    )
    for note in report.notes:
        stderr(f"note: {note}")
    if output_format is ValidateFormat.json:
        emit_json(report.to_json())
    else:
        text = report.to_github() if output_format is ValidateFormat.github else report.to_text()
        if text:
            stdout(text)
    stderr(report.summary())
    if not report.ok:
        raise typer.Exit(1)
