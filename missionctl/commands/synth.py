"""``missionctl synth``: synthesize behaviour trees by back-chaining, and export them."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._output import emit_json, stderr, stdout


class SynthFormat(StrEnum):
    text = "text"
    json = "json"
    dot = "dot"
    btcpp = "btcpp"


def synth(
    path: Annotated[
        Path,
        typer.Argument(
            help="A CapabilityLibrary file, or a Mission file (then -o DIR is required).",
            metavar="LIBRARY|MISSION",
        ),
    ],
    goal: Annotated[
        list[str] | None,
        typer.Option(
            "--goal",
            "-g",
            help="Goal condition; repeat it for a conjunction (all must hold). Library only.",
            metavar="CONDITION",
        ),
    ] = None,
    output_format: Annotated[
        SynthFormat,
        typer.Option(
            "--format",
            "-f",
            help="text, json ({type, name, children} per node), dot (Graphviz) or btcpp "
            "(BehaviorTree.CPP v4 XML). A mission writes every format.",
        ),
    ] = SynthFormat.text,
    output: Annotated[
        Path | None,
        typer.Option(
            "--output",
            "-o",
            help="Write to this file (library) or folder (mission), not stdout.",
            metavar="FILE|DIR",
        ),
    ] = None,
    alternatives: Annotated[
        bool,
        typer.Option(
            "--alternatives",
            help="Keep every achiever of a condition as a further fallback branch, cheapest first.",
        ),
    ] = False,
    as_json: Annotated[
        bool,
        typer.Option("--json", help="Same as --format json; for a mission, print the summary."),
    ] = False,
) -> None:
    """Synthesize behaviour trees by back-chaining, and export them."""
    from missionctl.bt import export, synthesize, write_mission_trees
    from missionctl.bt.formats import write_text
    from missionctl.bt.sources import load_source
    from missionctl.files import check_outputs
    from missionctl.spec import Mission

    source = load_source(path)
    if isinstance(source, Mission):
        if goal:
            raise typer.BadParameter(
                "a mission's goals come from its libraries", param_hint="--goal"
            )
        if output is None:
            raise typer.BadParameter("a mission needs an output folder", param_hint="-o")
        summary = write_mission_trees(source, output, alternatives=alternatives)
        files = sum(len(t["files"]) for a in summary["agents"] for t in a["trees"])
        stderr(f"wrote {files} files for {len(summary['agents'])} agents under {output}")
        if as_json:
            emit_json(summary)
        else:
            for agent in summary["agents"]:
                for tree in agent["trees"]:
                    sensed = ", ".join(tree["unexpanded"]) or "-"
                    stdout(f"{agent['agent']}/{tree['tree']}: unexpanded {sensed}")
        return
    if not goal:
        raise typer.BadParameter("name the goal condition of a library", param_hint="--goal")
    result = synthesize(source, goal, alternatives=alternatives)
    fmt = SynthFormat.json if as_json else output_format
    text = export(result.tree, fmt.value)
    if result.unexpanded:
        stderr(f"note: unexpanded (sensed) conditions: {', '.join(result.unexpanded)}")
    if output is None:
        stdout(text)
    else:
        check_outputs({"-o": output}, {"the library": path})
        write_text(output, text)
        stderr(f"wrote {output}")
