"""The ``missionctl`` command line: parse, call the library, print, and map errors to exit codes.

Exit codes: 0 success; 1 invalid input or an infeasible request (a :class:`MissionctlError`);
2 a usage error (typer/click). No logic lives here; heavy libraries are imported inside the
commands so that ``missionctl --help`` stays fast.
"""

from __future__ import annotations

import json
import sys
from enum import StrEnum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
import typer.core

from missionctl.errors import MissionctlError

app = typer.Typer(
    name="missionctl",
    help="Plan and run inspection missions for fleets of aerial robots in underground mines.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


@app.callback()
def _root() -> None:
    """Plan and run inspection missions for fleets of aerial robots in underground mines."""


def _emit_json(payload: object) -> None:
    """One JSON document on stdout, as every ``--json`` contract says."""
    sys.stdout.write(json.dumps(payload, indent=2, sort_keys=False) + "\n")


def _stderr(message: str) -> None:
    sys.stderr.write(message + "\n")


def _policy_name(value: str | None) -> str | None:
    """``--policy``: a name in the allocation policy registry, the one list of policies.

    The registry is read only when the option is given, so ``missionctl --help`` does not import
    the allocation package, and a policy registered after import (a plugin, a test) is valid.
    """
    if value is None:
        return None
    from missionctl.allocation import policy_names

    if value not in policy_names():
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(policy_names())}")
    return value


def _complete_policy(incomplete: str) -> list[str]:
    from missionctl.allocation import policy_names

    return [name for name in policy_names() if name.startswith(incomplete)]


class PolicyCommand(typer.core.TyperCommand):
    """A command whose ``--policy`` help lists the registry's policies, read when help is shown."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._policy = next(p for p in self.params if p.name == "policy")
        self._policy_help = getattr(self._policy, "help", None) or ""

    def format_help(self, ctx: Any, formatter: Any) -> None:
        from missionctl.allocation import policy_summaries

        lines = "; ".join(f"{name}: {text}" for name, text in policy_summaries().items())
        self._policy.help = f"{self._policy_help} {lines}."  # type: ignore[attr-defined]
        super().format_help(ctx, formatter)


# ---------------------------------------------------------------------------------------------
# validate


class ValidateFormat(StrEnum):
    text = "text"
    json = "json"
    github = "github"


def _github_escape(text: str) -> str:
    return text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


@app.command()
def validate(
    paths: Annotated[
        list[Path], typer.Argument(help="Mission or capability-library files, or folders of them.")
    ],
    output_format: Annotated[
        ValidateFormat,
        typer.Option("--format", "-f", help="text, json (a list of problems) or github."),
    ] = ValidateFormat.text,
) -> None:
    """Check documents against their schemas and cross-references. Exit 1 if any is invalid."""
    from missionctl.spec import validate_paths

    report = validate_paths(paths)
    if output_format is ValidateFormat.json:
        _emit_json(
            [
                {
                    "file": loc.file,
                    "line": loc.line,
                    "column": loc.column,
                    "path": loc.path,
                    "message": msg,
                }
                for loc, msg in report.problems
            ]
        )
    elif output_format is ValidateFormat.github:
        for loc, msg in report.problems:
            sys.stdout.write(
                f"::error file={loc.file},line={loc.line},col={loc.column}::{_github_escape(msg)}\n"
            )
    else:
        for loc, msg in report.problems:
            sys.stdout.write(f"{loc.prefix()}: {msg}\n")
    n = len(report.files)
    if report.ok:
        _stderr(f"{n} file{'s' if n != 1 else ''} valid")
    else:
        p = len(report.problems)
        _stderr(f"{p} problem{'s' if p != 1 else ''} in {n} file{'s' if n != 1 else ''} checked")
        raise typer.Exit(1)


# ---------------------------------------------------------------------------------------------
# synth  (behaviour trees)


class SynthFormat(StrEnum):
    text = "text"
    json = "json"
    dot = "dot"
    btcpp = "btcpp"


@app.command()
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
        _stderr(f"wrote {files} files for {len(summary['agents'])} agents under {output}")
        if as_json:
            _emit_json(summary)
        else:
            for agent in summary["agents"]:
                for tree in agent["trees"]:
                    sensed = ", ".join(tree["unexpanded"]) or "-"
                    sys.stdout.write(f"{agent['agent']}/{tree['tree']}: unexpanded {sensed}\n")
        return
    if not goal:
        raise typer.BadParameter("name the goal condition of a library", param_hint="--goal")
    result = synthesize(source, goal, alternatives=alternatives)
    fmt = SynthFormat.json if as_json else output_format
    text = export(result.tree, fmt.value)
    if result.unexpanded:
        _stderr(f"note: unexpanded (sensed) conditions: {', '.join(result.unexpanded)}")
    if output is None:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    else:
        write_text(output, text)
        _stderr(f"wrote {output}")


# ---------------------------------------------------------------------------------------------
# map  (import, info, render)

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap

map_app = typer.Typer(
    name="map",
    help="Import, inspect and draw voxel maps.",
    no_args_is_help=True,
    rich_markup_mode=None,
)
app.add_typer(map_app, name="map")


class UpAxis(StrEnum):
    z = "z"
    y = "y"


def _parse_point(text: str, option: str) -> tuple[float, float, float]:
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, z = (float(p) for p in parts)
    except ValueError:
        raise typer.BadParameter(f"'{text}' is not a point x,y,z", param_hint=option) from None
    return (x, y, z)


def _print_map_info(info: dict[str, Any]) -> None:
    def vec(v: list[float]) -> str:
        return "(" + ", ".join(f"{float(c):.2f}" for c in v) + ")"

    shape = " x ".join(str(n) for n in info["shape"])
    sys.stdout.write(
        f"shape: {shape}\n"
        f"resolution_m: {info['resolution_m']:g}\n"
        f"origin_m: {vec(info['origin_m'])}\n"
        f"bounds_min_m: {vec(info['bounds_min_m'])}\n"
        f"bounds_max_m: {vec(info['bounds_max_m'])}\n"
        f"free: {info['free']}\noccupied: {info['occupied']}\nunknown: {info['unknown']}\n"
    )


def _read_map(path: Path) -> VoxelMap:
    from missionctl.maps.importers import import_map
    from missionctl.report.progress import DelayedProgress

    progress = DelayedProgress()
    try:
        return import_map(path, report=progress)
    finally:
        progress.stop()


@map_app.command("import")
def map_import(
    src: Annotated[
        Path,
        typer.Argument(
            help="Mesh (STL, OBJ, PLY, OFF, glTF), point cloud (PCD, PLY, XYZ), OctoMap "
            "(.bt, .ot) or Gazebo world (.sdf).",
            metavar="SRC",
        ),
    ],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="The voxel map to write (.npz).", metavar="OUT")
    ],
    resolution_m: Annotated[
        float | None,
        typer.Option(
            "--resolution",
            "-r",
            help="Voxel size [m] (> 0). Required except for OctoMaps (default: their own).",
        ),
    ] = None,
    up: Annotated[
        UpAxis, typer.Option("--up", help="Up axis of the mesh or cloud; y is rotated to z.")
    ] = UpAxis.z,
    free_seed: Annotated[
        list[str] | None,
        typer.Option(
            "--free-seed",
            help="A point x,y,z in open space to flood-fill free space from (repeatable; "
            "default: the largest enclosed open region).",
            metavar="X,Y,Z",
        ),
    ] = None,
    gap_voxels: Annotated[
        int,
        typer.Option(
            "--gap-voxels", min=0, help="Close holes up to twice this many voxels before the fill."
        ),
    ] = 1,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the new map's info as one JSON document.")
    ] = False,
) -> None:
    """Voxelize a mesh, point cloud, OctoMap or Gazebo world into a .npz voxel map."""
    from missionctl.maps.importers import import_map
    from missionctl.report.progress import DelayedProgress

    seeds = [_parse_point(p, "--free-seed") for p in free_seed or []]
    if output.suffix.lower() != ".npz":  # refused before a long import, not after it
        raise typer.BadParameter(f"'{output}' must be named *.npz", param_hint="--output")
    progress = DelayedProgress()
    try:
        vm = import_map(
            src,
            resolution_m=resolution_m,
            up="y" if up is UpAxis.y else "z",
            free_seeds_m=seeds,
            gap_voxels=gap_voxels,
            report=progress,
        )
    finally:
        progress.stop()
    vm.save(output)
    info = vm.info()
    _stderr(f"wrote {output}")
    if as_json:
        _emit_json({"output": str(output), **info})
    else:
        _print_map_info(info)


@map_app.command("info")
def map_info(
    map_path: Annotated[Path, typer.Argument(help="A voxel map (.npz) or OctoMap.", metavar="MAP")],
    as_json: Annotated[
        bool,
        typer.Option(
            "--json",
            help="One JSON document: shape, resolution_m, origin_m, bounds_min_m, bounds_max_m, "
            "free, occupied, unknown.",
        ),
    ] = False,
) -> None:
    """Print a map's shape, resolution, origin, bounds and voxel counts."""
    info = _read_map(map_path).info()
    if as_json:
        _emit_json(info)
    else:
        _print_map_info(info)


@map_app.command("render")
def map_render(
    map_path: Annotated[Path, typer.Argument(help="A voxel map (.npz) or OctoMap.", metavar="MAP")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="The PNG to write.", metavar="PNG")
    ],
    z: Annotated[
        float | None,
        typer.Option("--z", help="Draw the horizontal slice at this height [m], not a top view."),
    ] = None,
) -> None:
    """Draw a map top-down (free where any voxel of a column is free), or a slice at --z."""
    from missionctl.maps.render import render_map

    vm = _read_map(map_path)
    render_map(vm, output, z=z)
    _stderr(f"wrote {output}")


# ---------------------------------------------------------------------------------------------
# plan  (allocation)


@app.command(cls=PolicyCommand)
def plan(
    mission_path: Annotated[Path, typer.Argument(metavar="MISSION", help="A Mission file.")],
    policy: Annotated[
        str | None,
        typer.Option(
            "--policy",
            "-p",
            metavar="NAME",
            callback=_policy_name,
            autocompletion=_complete_policy,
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
) -> None:
    """Plan the first auction from the mission's start state, for the tasks available at t = 0."""
    from dataclasses import replace

    from missionctl.allocation import plan_mission
    from missionctl.spec import load_mission

    mission = load_mission(mission_path)
    if radius_m is not None or k_nearest is not None:
        auction = replace(
            mission.auction,
            radius_m=mission.auction.radius_m if radius_m is None else radius_m,
            k_nearest=mission.auction.k_nearest if k_nearest is None else k_nearest,
        )
        mission = replace(mission, auction=auction)
    result = plan_mission(mission, policy=policy)
    for warning in result.warnings:
        _stderr(f"warning: {warning}")
    if result.deferred:
        _stderr(f"note: not planned, added later by the operator: {', '.join(result.deferred)}")
    doc = result.to_json()
    if as_json:
        _emit_json(doc)
        return
    from rich.console import Console

    from missionctl.report.plan_tables import plan_summary, plan_tables

    console = Console(file=sys.stdout)
    for table in plan_tables(doc, queues=result.queues is not None):
        console.print(table)
    console.print(plan_summary(doc))


# ---------------------------------------------------------------------------------------------
# run  (mission loop, dry run and PX4)


@app.command(cls=PolicyCommand)
def run(
    mission_path: Annotated[Path, typer.Argument(metavar="MISSION", help="Mission YAML file.")],
    policy: Annotated[
        str | None,
        typer.Option(
            metavar="NAME",
            callback=_policy_name,
            autocompletion=_complete_policy,
            help="Override auction.policy.",
        ),
    ] = None,
    seed: Annotated[
        int,
        typer.Option(
            help="Reserved: a run has no randomness (the map's seed is map.generator.seed), "
            "so the report is the same for every seed."
        ),
    ] = 0,
    report: Annotated[
        Path | None, typer.Option(help="Write the report JSON (the documented contract) here.")
    ] = None,
    plot: Annotated[
        Path | None, typer.Option(help="Write a top-down plot of the agents' paths (PNG).")
    ] = None,
    realtime: Annotated[
        bool, typer.Option("--realtime", help="Pace the dry run to wall-clock time.")
    ] = False,
    fail: Annotated[
        list[str] | None,
        typer.Option("--fail", metavar="AGENT@T", help="The agent stops dead at T s (repeat)."),
    ] = None,
    comm_loss: Annotated[
        list[str] | None,
        typer.Option(
            "--comm-loss", metavar="AGENT@T0-T1", help="The agent's radio is down T0..T1 s."
        ),
    ] = None,
    add_task: Annotated[
        list[str] | None,
        typer.Option("--add-task", metavar="ID:x,y,z@T", help="The operator adds a task at T s."),
    ] = None,
    cancel_task: Annotated[
        list[str] | None,
        typer.Option("--cancel-task", metavar="ID@T", help="The operator cancels a task at T s."),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the report JSON on stdout (tables to stderr).")
    ] = False,
    px4: Annotated[
        bool, typer.Option("--px4", help="Fly PX4 vehicles over MAVLink (each agent's link:).")
    ] = False,
    emulate: Annotated[
        bool, typer.Option("--emulate", help="With --px4: start emulated PX4s on loopback first.")
    ] = False,
    time_scale: Annotated[
        float, typer.Option(min=0.1, help="With --emulate: run the emulated PX4s this much faster.")
    ] = 1.0,
) -> None:
    """Run a mission: auction rounds, behaviour trees, faults, report (dry run unless --px4)."""
    import functools

    from rich.console import Console
    from rich.live import Live

    from missionctl.mission import AddTask, MissionProgress, load_mission_map, run_mission
    from missionctl.mission.scripting import (
        parse_add_task,
        parse_cancel_task,
        parse_comm_loss,
        parse_fail,
    )
    from missionctl.report import agent_table, mission_table, report_json, task_table
    from missionctl.report.live import progress_table
    from missionctl.report.output import check_output_path, write_text
    from missionctl.spec import load_mission

    mission = load_mission(mission_path)
    faults = [parse_fail(f, mission) for f in fail or []]
    faults += [parse_comm_loss(c, mission) for c in comm_loss or []]
    adds: tuple[AddTask, ...] = ()
    for a in add_task or []:
        adds += (parse_add_task(a, mission, adds),)
    cancels = [parse_cancel_task(c, mission, adds) for c in cancel_task or []]
    # Before the mission flies: a result that cannot be written would be lost with it.
    if report is not None:
        check_output_path(report, "--report")
    if plot is not None:
        from missionctl.report.plot import plot_formats

        check_output_path(plot, "--plot", suffixes=plot_formats())
    err = Console(stderr=True)
    live = Live(console=err, refresh_per_second=8, transient=True) if err.is_terminal else None
    last: list[MissionProgress] = []

    def on_progress(snapshot: MissionProgress) -> None:
        # Rendering every simulated step would dominate a dry run; rich refreshes at 8 Hz.
        if live is not None and (not last or snapshot.t_s - last[0].t_s >= 1.0 or realtime):
            last[:] = [snapshot]
            live.update(progress_table(snapshot))

    if emulate and not px4:
        raise typer.BadParameter("--emulate needs --px4", param_hint="--emulate")
    grid = load_mission_map(mission)  # once: the run and the plot share it

    # The options every backend shares; the PX4 session adds its vehicles, clock and step.
    fly = functools.partial(
        run_mission,
        policy=policy,
        seed=seed,
        faults=faults,
        operator_events=[*adds, *cancels],
        realtime=realtime,
        progress=on_progress,
        voxel_map=grid,
    )

    if live is not None:
        live.start()
    try:
        if px4:
            from missionctl.vehicles.px4 import px4_session

            with px4_session(
                mission, emulate=emulate, voxel_map=grid, time_scale=time_scale if emulate else 1.0
            ) as session:
                result = fly(
                    session.mission,
                    vehicles=session.vehicles,
                    clock=session.clock,
                    dt_s=session.dt_s,
                )
        else:
            result = fly(mission)
    finally:
        if live is not None:
            live.stop()
    if report is not None:
        write_text(report, report_json(result), "--report")
        _stderr(f"wrote {report}")
    if plot is not None:
        from missionctl.report.plot import plot_paths

        plot_paths(result, grid, plot, title=mission.name)
        _stderr(f"wrote {plot}")
    out = err if as_json else Console()
    for table in (mission_table(result), task_table(result), agent_table(result)):
        out.print(table)
    if as_json:
        sys.stdout.write(report_json(result))


# ---------------------------------------------------------------------------------------------
# emulate  (PX4-like vehicles)


@app.command()
def emulate(
    vehicles: Annotated[
        int | None,
        typer.Option(
            "--vehicles",
            "-n",
            min=1,
            help="Number of vehicles (default: one per agent of --mission, else 1).",
        ),
    ] = None,
    map_path: Annotated[
        Path | None,
        typer.Option("--map", metavar="MAP", help="Voxel map (.npz) to collide with."),
    ] = None,
    faults_path: Annotated[
        Path | None,
        typer.Option("--faults", metavar="FILE", help="YAML/JSON fault file (docs/px4.md)."),
    ] = None,
    mission_path: Annotated[
        Path | None,
        typer.Option(
            "--mission",
            metavar="MISSION",
            help="Take spawn points, link ports and (without --map) the map from a mission.",
        ),
    ] = None,
    host: Annotated[str, typer.Option(help="Address the vehicles send to (the GCS).")] = (
        "127.0.0.1"
    ),
    base_port: Annotated[
        int, typer.Option(help="GCS port of vehicle 0; vehicle i uses BASE_PORT + i.")
    ] = 14540,
    vehicle_base_port: Annotated[
        int,
        typer.Option(help="Port vehicle 0 listens on (PX4 SITL: 14580); 0: any free port."),
    ] = 14580,
    time_scale: Annotated[
        float, typer.Option(min=0.01, help="Run PX4 time this many times faster than real time.")
    ] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the position noise and packet loss.")] = 0,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the endpoints as JSON on stdout, then run.")
    ] = False,
) -> None:
    """Run PX4-like vehicles on UDP (system id i+1, sending to HOST:BASE_PORT+i) until Ctrl-C."""
    import signal
    import threading

    from missionctl.emulator import load_faults, start_fleet
    from missionctl.emulator.fleet import link_port
    from missionctl.vehicles.px4 import signing_key_from_env

    mission = None
    if mission_path is not None:
        from missionctl.spec import load_mission

        mission = load_mission(mission_path)
    n = vehicles if vehicles is not None else (len(mission.agents) if mission else 1)
    spawns = [(2.0 * i, 0.0, 0.0) for i in range(n)]
    ports = [base_port + i for i in range(n)]
    if mission is not None:
        for i, agent in enumerate(mission.agents[:n]):
            spawns[i] = agent.start_m
            if agent.link and agent.link.startswith(("udpin:", "udp:")):
                ports[i] = link_port(agent.link)[1]
    world = None
    if map_path is not None:
        from missionctl.maps import load_map
        from missionctl.spec.model import MapSpec

        world = load_map(MapSpec(file=map_path))
    elif mission is not None:
        from missionctl.maps import load_map

        world = load_map(mission.map)
    plan = load_faults(faults_path) if faults_path is not None else None
    try:
        fleet = start_fleet(
            n,
            map=world,
            faults=plan,
            time_scale=time_scale,
            spawns_enu_m=spawns,
            gcs_ports=ports,
            vehicle_ports=[vehicle_base_port + i if vehicle_base_port else 0 for i in range(n)],
            host=host,
            seed=seed,
            signing_key=signing_key_from_env(),
        )
    except OSError as exc:
        raise MissionctlError(f"cannot bind the emulator's UDP ports: {exc}") from None
    endpoints = [
        {
            "system_id": s.system_id,
            "listens": f"{s.bound_address[0]}:{s.bound_address[1]}",
            "sends_to": f"{s.gcs_address[0]}:{s.gcs_address[1]}",
            "dispatcher_url": url,
            "spawn_enu_m": list(spawns[i]),
        }
        for i, (s, url) in enumerate(zip(fleet.servers, fleet.urls, strict=True))
    ]
    if as_json:
        _emit_json({"vehicles": endpoints, "time_scale": time_scale})
        sys.stdout.flush()
    for e in endpoints:
        _stderr(f"PX4 emulator: system {e['system_id']} on {e['listens']} -> {e['sends_to']}")
    _stderr("running; Ctrl-C to stop")
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        fleet.stop()
    _stderr("stopped")


def main() -> None:
    """Console entry point: run the app, turning library errors into a message and exit code 1."""
    try:
        app()
    except MissionctlError as exc:
        _stderr(f"error: {exc}")
        sys.exit(1)


if __name__ == "__main__":
    main()
