"""The reference system's experiments on the real maps, beside the published numbers.

Runs, with the dry-run simulator (``run_mission``):

- the three cave scenarios (5 agents, 25 tasks) on the real LTU cave
  (``tests/data/cave_ltu/cave_world1_0p5m.npz``): (i) starts near the middle of the tasks,
  (ii) the same tasks from the far end of the cave, (iii) as (i) with the busiest agent failing
  on its way to its second task, under ``reassign``;
- the field test (3 agents, 7 tasks, T7 added at 116 s) on the real GM-KUM mine
  (``tests/data/mine_gm_kum/GM-KUM_0p5m.npz``);
- the single-agent ``tour`` baseline over the 25 cave tasks;

for the policies ``reactive`` (the reference auction) and ``bundle``, and prints one table with the
paper's numbers (benchmarks/README.md, "Published results") and the bundle-vs-reactive margins.
It also times the 5 x 25 cave mission (goal: at most 5 s of wall time) against a reference loop
that ticks every agent's tree on every step. Points are placed deterministically by
:mod:`missionctl.maps.placement` in the largest free component of each map.

Run: ``python benchmarks/reference_experiments.py [--plots DIR]`` from the repository root.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from missionctl.dry_run import run_mission
from missionctl.maps import load_map
from missionctl.maps.placement import pick_starts, pick_task_points
from missionctl.mission import VirtualClock
from missionctl.planning import Planner
from missionctl.report import MissionReport
from missionctl.spec import (
    Agent,
    AuctionSettings,
    DefaultBehaviour,
    Fault,
    MapSpec,
    Mission,
    Task,
    load_library,
)
from missionctl.vehicles.sim import SimVehicle

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
CAVE = DATA / "cave_ltu" / "cave_world1_0p5m.npz"
MINE = DATA / "mine_gm_kum" / "GM-KUM_0p5m.npz"
LIBRARY = ROOT / "capability_libraries" / "px4_quadrotor.yaml"

#: benchmarks/README.md, "Published results": (duration [s] or None, distance to tasks or None,
#: total [m]).
PAPER: dict[str, tuple[float | None, float | None, float]] = {
    "field": (311.0, 143.7, 294.0),
    "cave (i)": (503.0, None, 1659.0),
    "cave (ii)": (None, None, 2443.0),
    "cave (iii)": (None, None, 1720.0),
    "tour": (900.0, None, 1535.0),
}
#: Cruise speed [m/s] and dwell [s]; 2 m/s and 5 s give the paper's tour (1535 m in ~900 s).
CAVE_SPEED_MPS, CAVE_DWELL_S = 2.0, 5.0
FIELD_SPEED_MPS, FIELD_DWELL_S = 1.0, 10.0


def _mission(
    name: str,
    map_file: Path,
    starts: list[tuple[float, float, float]],
    tasks: list[Task],
    *,
    speed_mps: float,
    reallocation: str = "assume_done",
    faults: tuple[Fault, ...] = (),
) -> Mission:
    library = load_library(LIBRARY)
    agents = tuple(
        Agent(name=f"uav{i + 1}", library=library, start_m=s, speed_mps=speed_mps)
        for i, s in enumerate(starts)
    )
    return Mission(
        name=name,
        map=MapSpec(file=map_file),
        agents=agents,
        tasks=tuple(tasks),
        auction=AuctionSettings(
            rate_hz=0.2,
            reallocation=reallocation,  # type: ignore[arg-type]
            reallocation_timeout_s=30.0,
            heartbeat_timeout_s=5.0,
        ),
        default_behaviour=DefaultBehaviour(idle_timeout_s=20.0),
        faults=faults,
    )


def cave_scenarios(vm: Any) -> dict[str, Mission]:
    points = pick_task_points(vm, 25, seed=1, clearance_m=1.5)
    tasks = [Task(id=f"T{j + 1}", location_m=p, dwell_s=CAVE_DWELL_S) for j, p in enumerate(points)]
    middle = tuple(float(c) for c in np.mean(points, axis=0))
    s1 = pick_starts(vm, 5, near_m=middle)  # type: ignore[arg-type]
    far = max(points, key=lambda p: float(np.linalg.norm(np.subtract(p, s1[0]))))
    s2 = pick_starts(vm, 5, near_m=far)
    kw: dict[str, Any] = {"speed_mps": CAVE_SPEED_MPS}
    return {
        "cave (i)": _mission("cave_i", CAVE, s1, tasks, **kw),
        "cave (ii)": _mission("cave_ii", CAVE, s2, tasks, **kw),
        # The fault is set per policy from its scenario (i) run: see busiest_agent_fails.
        "cave (iii)": _mission("cave_iii", CAVE, s1, tasks, reallocation="reassign", **kw),
        "tour": _mission("tour", CAVE, s1[:1], tasks, **kw),
    }


def field_scenario(vm: Any) -> Mission:
    points = pick_task_points(vm, 7, seed=1, clearance_m=1.0)
    tasks = [
        Task(
            id=f"T{j + 1}",
            location_m=p,
            dwell_s=FIELD_DWELL_S,
            added_at_s=116.0 if j == 6 else 0.0,
        )
        for j, p in enumerate(points)
    ]
    # The field test's drones started together at one end of the drifts.
    west = min(points, key=lambda p: p[0])
    starts = pick_starts(vm, 3, near_m=west, clearance_m=0.5, headroom_m=2.0)
    return _mission("field", MINE, starts, tasks, speed_mps=FIELD_SPEED_MPS)


#: Policies compared: name -> (auction.policy, auction.objective). ``bundle`` is the default
#: objective (makespan); ``bundle/distance`` the least distance within 5 % of it.
POLICIES: dict[str, tuple[str, str]] = {
    "reactive": ("reactive", "makespan"),
    "bundle": ("bundle", "makespan"),
    "bundle/distance": ("bundle", "distance"),
}


def _with_policy(mission: Mission, policy: str) -> Mission:
    name, objective = POLICIES.get(policy, (policy, "makespan"))
    auction = dataclasses.replace(mission.auction, policy=name, objective=objective)  # type: ignore[arg-type]
    return dataclasses.replace(mission, auction=auction)


def busiest_agent_fails(nominal: MissionReport) -> Fault:
    """Scenario (iii)'s fault: in the (i) run, the agent with most tasks, mid-mission.

    It fails halfway along the flight to its task whose flight is nearest the middle of the
    task phase (half the time of the last finish), so it always dies holding a task.
    """
    busiest = max(nominal.agents, key=lambda a: len(a.tasks))
    mid = max(t.finished_s or 0.0 for t in nominal.tasks) / 2
    flights = []
    for e in nominal.events:
        if e.type == "started" and e.agent == busiest.name:
            arrived = next(
                a.t_s
                for a in nominal.events
                if a.type == "arrived" and a.agent == busiest.name and a.task == e.task
            )
            flights.append((e.t_s + arrived) / 2)
    fail_at = min(flights, key=lambda t: abs(t - mid))
    return Fault(agent=busiest.name, fail_at_s=round(fail_at, 1))


def _row(label: str, policy: str, r: MissionReport) -> list[str]:
    done = sum(1 for t in r.tasks if t.finished_s is not None)
    d, to_tasks, total = PAPER[label]
    paper = " / ".join(
        "—" if v is None else f"{v:.0f}" if i != 1 else f"{v:.1f}"
        for i, v in enumerate((d, to_tasks, total))
    )
    return [
        label,
        policy,
        f"{r.duration_s:.1f}",
        f"{r.distance_to_tasks_m:.1f}",
        f"{r.total_distance_m:.1f}",
        f"{r.total_distance_m / len(r.agents):.1f}",
        f"{done}/{len(r.tasks)}",
        str(r.rounds),
        f"{r.bytes_exchanged / max(r.duration_s, 1e-9):.0f}",
        paper,
    ]


def _margin(reference: float, other: float) -> str:
    return f"{100 * (reference - other) / reference:+.1f} %"


def _print_table(header: list[str], rows: list[list[str]]) -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    line = "| " + " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + " |"
    print(line)
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print("| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |")


def _no_skip_vehicles(mission: Mission, vm: Any) -> dict[str, SimVehicle]:
    """Sim vehicles that cannot tell ``busy()``, so the agent ticks its tree on every step."""

    class EveryTick(SimVehicle):
        def busy(self) -> None:
            return None

    out: dict[str, SimVehicle] = {}
    for a in mission.agents:
        v = EveryTick(
            a.name,
            start_m=a.start_m,
            grid=vm,
            speed_mps=a.speed_mps,
            vertical_speed_mps=a.vertical_speed_mps,
        )
        out[a.name] = v
    return out


def wall_time(mission: Mission, vm: Any) -> list[list[str]]:
    """Wall time of the 5 x 25 mission: cold (graph + fields), warm, and the every-tick loop."""
    rows = []
    t0 = time.perf_counter()
    planner = Planner(vm, mission.map.risk)
    cold = run_mission(mission, voxel_map=vm, planner=planner)
    t_cold = time.perf_counter() - t0
    t0 = time.perf_counter()
    warm = run_mission(mission, voxel_map=vm, planner=planner)
    t_warm = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = run_mission(
        mission,
        voxel_map=vm,
        planner=planner,
        vehicles=_no_skip_vehicles(mission, vm),
        clock=VirtualClock(),
    )
    t_ref = time.perf_counter() - t0
    same = ref.to_json() == warm.to_json() == cold.to_json()
    rows.append(["cold: new planner + mission", f"{t_cold:.2f}", f"{cold.duration_s:.1f}", "—"])
    rows.append(["warm: cached fields", f"{t_warm:.2f}", f"{warm.duration_s:.1f}", "1.00"])
    rows.append(
        [
            "reference: tick every step (warm)",
            f"{t_ref:.2f}",
            f"{ref.duration_s:.1f}",
            f"{t_ref / t_warm:.2f}",
        ]
    )
    rows.append(["identical reports", str(same), "", ""])
    return rows


def main(argv: list[str]) -> int:
    # ``--plots DIR`` also writes the top-down figure of every run there (like the paper's).
    plots = Path(argv[argv.index("--plots") + 1]) if "--plots" in argv else None
    if not CAVE.is_file() or not MINE.is_file():
        print(f"real maps not found under {DATA}", file=sys.stderr)
        return 1
    cave = load_map(MapSpec(file=CAVE))
    mine = load_map(MapSpec(file=MINE))
    cave_planner = Planner(cave, MapSpec().risk)
    mine_planner = Planner(mine, MapSpec().risk)
    scenarios = {"field": field_scenario(mine), **cave_scenarios(cave)}
    rows: list[list[str]] = []
    results: dict[tuple[str, str], MissionReport] = {}
    for label, mission in scenarios.items():
        vm, planner = (mine, mine_planner) if label == "field" else (cave, cave_planner)
        for policy in ["tour"] if label == "tour" else list(POLICIES):
            m = _with_policy(mission, policy)
            if label == "cave (iii)":
                m = dataclasses.replace(
                    m, faults=(busiest_agent_fails(results["cave (i)", policy]),)
                )
            r = run_mission(m, voxel_map=vm, planner=planner)
            results[label, policy] = r
            rows.append(_row(label, policy, r))
            if plots is not None:
                from missionctl.report.plot import plot_paths

                plots.mkdir(parents=True, exist_ok=True)
                stem = f"{label}_{policy}".replace(" ", "_").replace("(", "").replace(")", "")
                plot_paths(
                    r, vm, plots / f"{stem.replace('/', '_')}.png", title=f"{label} {policy}"
                )
    print("## Reference experiments (dry run on the real maps)\n")
    _print_table(
        [
            "scenario",
            "policy",
            "duration [s]",
            "to tasks [m]",
            "total [m]",
            "per agent [m]",
            "tasks",
            "rounds",
            "bytes/s",
            "paper: s / to tasks / total m",
        ],
        rows,
    )
    for policy in POLICIES:
        if policy == "reactive":
            continue
        print(f"\n## {policy} vs reactive (positive = {policy} better)\n")
        margins = []
        for label in scenarios:
            if label == "tour":
                continue
            re, bu = results[label, "reactive"], results[label, policy]
            margins.append(
                [
                    label,
                    _margin(re.total_distance_m, bu.total_distance_m),
                    _margin(re.duration_s, bu.duration_s),
                ]
            )
        _print_table(["scenario", "total distance", "duration"], margins)
    for (label, policy), r in results.items():
        if label == "cave (iii)":
            fault = next(e for e in r.events if e.type == "agent_failed")
            print(f"\ncave (iii) {policy}: {fault.agent} failed at {fault.t_s:.1f} s")
    print("\n## Wall time of the 5 x 25 cave mission (scenario i, reactive)\n")
    _print_table(
        ["run", "wall [s]", "mission [s]", "ratio to warm"], wall_time(scenarios["cave (i)"], cave)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
