"""``missionctl plan``: the cost matrix and the first auction from the start state."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._maps import NoCacheOption
from missionctl.commands._output import emit_json, stderr
from missionctl.commands._policy import complete_policy, policy_name


def plan(
    mission_path: Annotated[Path, typer.Argument(metavar="MISSION", help="A Mission file.")],
    policy: Annotated[
        str | None,
        typer.Option(
            "--policy",
            "-p",
            metavar="NAME",
            callback=policy_name,
            autocompletion=complete_policy,
            help="Allocation policy; default: the mission's auction.policy.",
        ),
    ] = None,
    radius_m: Annotated[
        float | None,
        typer.Option(
            "--radius-m", min=0.0, help="Local policy: bid only within this path length [m]."
        ),
    ] = None,
    k_nearest: Annotated[
        int | None,
        typer.Option("--k-nearest", min=1, help="Local policy: bid only on the k nearest tasks."),
    ] = None,
    as_json: Annotated[
        bool,
        typer.Option("--json", help="Print one JSON document (agents, tasks, costs, awards...)."),
    ] = False,
    strict: Annotated[
        bool,
        typer.Option(
            "--strict", help="Warnings are errors: print them as errors and exit 1 if any."
        ),
    ] = False,
    no_cache: NoCacheOption = False,
) -> None:
    """Plan the first auction from the mission's start state, for the tasks available at t = 0."""
    from missionctl.allocation import plan_mission
    from missionctl.commands._maps import mission_map_cache, print_labelling
    from missionctl.maps.loading import load_mission_map
    from missionctl.mission.preflight import check_behaviour, mission_tasks, scripted_events
    from missionctl.report.progress import DelayedProgress
    from missionctl.spec import load_mission

    mission = load_mission(mission_path)
    # A plan for agents that could not fly would mislead: trees and primitives, as validate.
    check_behaviour(mission, mission_tasks(mission, scripted_events(mission, ())))
    cache = mission_map_cache(no_cache)
    setup = DelayedProgress()  # the map and planner set-up, when it takes over a second
    try:
        grid = load_mission_map(mission, cache=cache, report=setup)
        result = plan_mission(
            mission,
            policy=policy,
            radius_m=radius_m,
            k_nearest=k_nearest,
            voxel_map=grid,
            cache=cache,
            report=setup,
        )
    finally:
        setup.stop()
    print_labelling(grid, warnings=False)  # the map's warnings lead the plan's warnings
    if as_json:
        emit_json(result.to_json())
    else:
        from missionctl.report.plan_tables import print_plan

        print_plan(result)
    # After the tables, so that they cannot scroll the warnings away.
    if result.deferred:
        stderr(f"note: not planned, added later by the operator: {', '.join(result.deferred)}")
    for warning in result.warnings:
        stderr(f"{'error' if strict else 'warning'}: {warning}")
    if strict and result.warnings:
        raise typer.Exit(1)
