"""Benchmark: dry-run missions from 5 x 25 to 50 x 500 on one generated mine, and the 5 x 25 cave.

Each mission runs in a fresh child process, so its figures are a cold start. "wall" and "CPU"
are those of ``run_mission``: building the planner, the pre-flight checks, every cost-to-go field
(the pool's CPU, in other processes, apart) and the mission itself; the interpreter's start,
the imports and loading or generating the map are timed apart (they do not depend on the
mission). The real-time factor is the mission's duration over that wall time. The
mine is ``generate_tunnels(seed=1, size_m=(210, 100, 6))`` (95,357 free voxels); tasks are
``pick_task_points`` (seed 1, 1 m from rock), the agents start together on the floor near the
mine's first drift, at 2 m/s, 5 s dwell, 20 s idle timeout, 0.2 Hz rounds. For each size and
policy it prints the wall time, the peak resident memory of the child (``ru_maxrss``), the size
of the report JSON, the mission's duration, its rounds and events. Goals (issue 16):

- 50 x 500 with ``bundle`` in at most 60 s of wall time, 600 MB of peak memory and a 10 MB report;
- ``reactive`` at 50 x 500 in at most 15 s;
- the 5 x 25 cave mission (``reference_experiments.py`` scenario (i), LTU cave) at least 100
  times faster than real time from a cold start.

Growth (issue 17): ``--growth 100,1000,3000,10000`` runs 3 agents with that many tasks each, on
the same mine with the default policy (``reactive``), for a curve in tasks at a fixed fleet. Goal:
near linear, 3 x 10,000 in at most 5 minutes.

Run: ``python benchmarks/mission_scale.py [--sizes 5x25,10x100,20x200,50x500]
[--policies reactive,bundle] [--no-cave] [--growth 100,1000,3000,10000]`` from the repository
root.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The child: builds one mission, runs it cold, prints its figures as JSON.
_CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
sys.path.insert(0, sys.argv[1])
sys.path.insert(0, sys.argv[1] + "/benchmarks")
from mission_scale import build
mission, vm = build(sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), sys.argv[5])
from missionctl.dry_run import run_mission
t_map = time.perf_counter() - t0
t1, c1 = time.perf_counter(), time.process_time()
report = run_mission(mission, voxel_map=vm, max_duration_s=36000.0)
wall = time.perf_counter() - t1
cpu = time.process_time() - c1
kids = resource.getrusage(resource.RUSAGE_CHILDREN)
doc = json.dumps(report.to_json())
print(json.dumps({
    "wall_s": wall, "map_s": t_map, "cpu_s": cpu, "pool_cpu_s": kids.ru_utime + kids.ru_stime,
    "duration_s": report.duration_s, "rounds": report.rounds,
    "events": len(report.events), "report_bytes": len(doc.encode()),
    "done": sum(t.finished_s is not None for t in report.tasks), "tasks": len(report.tasks),
    "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
}))
"""


def build(kind: str, n_agents: int, n_tasks: int, policy: str) -> tuple[object, object]:
    """The mission of one size on the benchmark mine (``kind="mine"``) or the 5 x 25 LTU cave."""
    import dataclasses

    from missionctl.maps import generate_tunnels
    from missionctl.maps.placement import pick_starts, pick_task_points
    from missionctl.spec import (
        Agent,
        AuctionSettings,
        DefaultBehaviour,
        GeneratorSpec,
        MapSpec,
        Mission,
        Task,
        load_library,
    )

    if kind == "cave":
        from reference_experiments import CAVE, cave_scenarios

        from missionctl.maps import load_map

        vm = load_map(MapSpec(file=CAVE))
        mission = cave_scenarios(vm)["cave (i)"]
        auction = dataclasses.replace(mission.auction, policy=policy)
        return dataclasses.replace(mission, auction=auction), vm
    size = (210.0, 100.0, 6.0)
    vm = generate_tunnels(seed=1, size_m=size)
    points = pick_task_points(vm, n_tasks, seed=1, clearance_m=1.0)
    starts = pick_starts(vm, n_agents, near_m=(5.0, 50.0, 1.0), spacing_m=1.5, headroom_m=2.0)
    library = load_library(ROOT / "capability_libraries" / "px4_quadrotor.yaml")
    agents = tuple(
        Agent(name=f"uav{i + 1}", library=library, start_m=s, speed_mps=2.0)
        for i, s in enumerate(starts)
    )
    tasks = tuple(Task(id=f"T{j + 1}", location_m=p, dwell_s=5.0) for j, p in enumerate(points))
    mission = Mission(
        name=f"scale_{n_agents}x{n_tasks}",
        map=MapSpec(generator=GeneratorSpec(type="tunnels", seed=1, size_m=size)),
        agents=agents,
        tasks=tasks,
        auction=AuctionSettings(rate_hz=0.2, policy=policy),
        default_behaviour=DefaultBehaviour(idle_timeout_s=20.0),
    )
    return mission, vm


def run(kind: str, n_agents: int, n_tasks: int, policy: str) -> dict[str, float]:
    args = [sys.executable, "-c", _CHILD, str(ROOT), kind, str(n_agents), str(n_tasks), policy]
    out = subprocess.run(args, capture_output=True, text=True, check=False, cwd=ROOT)
    if out.returncode != 0:
        raise RuntimeError(out.stderr.strip().splitlines()[-1] if out.stderr else "child failed")
    result: dict[str, float] = json.loads(out.stdout.strip().splitlines()[-1])
    return result


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="5x25,10x100,20x200,50x500")
    parser.add_argument("--policies", default="reactive,bundle")
    parser.add_argument("--no-cave", action="store_true", help="skip the 5 x 25 cave mission")
    parser.add_argument(
        "--growth", default="", help="3 agents with each of these task counts (reactive only)"
    )
    args = parser.parse_args(argv)
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes.split(",") if s]
    header = (
        "| mission | policy | wall s | CPU s (+ pool) | imports + map s | peak RSS MB | report MB "
        "| duration s | real-time factor | rounds | events | tasks done |"
    )
    print(header)
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    cases = [("mine", a, t, args.policies.split(",")) for a, t in sizes]
    if not args.no_cave:
        cases.append(("cave", 5, 25, args.policies.split(",")))
    cases += [("mine", 3, int(n), ["reactive"]) for n in args.growth.split(",") if n]
    for kind, n_agents, n_tasks, policies in cases:
        for policy in policies:
            r = run(kind, n_agents, n_tasks, policy)
            label = f"{n_agents} x {n_tasks}" + (" LTU cave (i)" if kind == "cave" else " mine")
            print(
                f"| {label} | {policy} | {r['wall_s']:.1f} "
                f"| {r['cpu_s']:.1f} (+ {r['pool_cpu_s']:.1f}) | {r['map_s']:.1f} "
                f"| {r['maxrss_mb']:.0f} | {r['report_bytes'] / 1e6:.2f} | {r['duration_s']:.1f} "
                f"| {r['duration_s'] / r['wall_s']:.0f}x | {r['rounds']:.0f} | {r['events']:.0f} "
                f"| {r['done']:.0f}/{r['tasks']:.0f} |",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
