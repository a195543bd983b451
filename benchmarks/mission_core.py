"""The 5 x 25 cave mission, simulated by this tree and by an older commit in the same run.

The mission is scenario (i) of ``benchmarks/reference_experiments.py`` (5 agents, 25 tasks on
the real LTU cave, ``reactive``), built once by this tree's script and given to both sides. Each
side runs in its own subprocess, with a warm planner (its cost-to-go fields computed by a first,
untimed run), and the sides alternate, so that both see the same machine load; the figures are
medians of the process's CPU time (less sensitive to other processes than wall time) and of
wall time. The older side is checked out into a temporary git worktree.

Run: ``python benchmarks/mission_core.py [--against REF] [--rounds N]`` from the repository root
(default REF: ``d2c7a7a``, the commit before coordinator and agents spoke in messages).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from missionctl.spec import Mission

ROOT = Path(__file__).resolve().parents[1]

#: Run inside each side's tree: prints the wall times of ``repeat`` warm runs as JSON.
_CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])  # the side's own missionctl
try:
    from missionctl.dry_run import run_mission
except ImportError:  # before the mission core moved the dry run above the vehicles
    from missionctl.mission import run_mission
from missionctl.maps import load_map
from missionctl.planning import Planner
from missionctl.spec import load_mission
mission = load_mission(sys.argv[3])
vm = load_map(mission.map)
planner = Planner(vm, mission.map.risk)
first = run_mission(mission, voxel_map=vm, planner=planner)
times, cpu = [], []
for _ in range(int(sys.argv[2])):
    t0, c0 = time.perf_counter(), time.process_time()
    report = run_mission(mission, voxel_map=vm, planner=planner)
    times.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)
out = {"times_s": times, "cpu_s": cpu, "duration_s": report.duration_s, "rounds": report.rounds}
print(json.dumps(out))
"""


def _mission_yaml(mission: Mission, map_file: Path, library: Path) -> str:
    """The scenario as a mission file (JSON is YAML) that every version of missionctl reads."""
    a = mission.auction
    doc = {
        "kind": "Mission",
        "name": mission.name,
        "map": {"file": str(map_file)},
        "agents": [
            {
                "name": x.name,
                "library": str(library),
                "start_m": list(x.start_m),
                "speed_mps": x.speed_mps,
            }
            for x in mission.agents
        ],
        "tasks": [
            {"id": t.id, "location_m": list(t.location_m), "dwell_s": t.dwell_s}
            for t in mission.tasks
        ],
        "auction": {
            "rate_hz": a.rate_hz,
            "policy": a.policy,
            "reallocation": {"policy": a.reallocation, "timeout_s": a.reallocation_timeout_s},
            "heartbeat_timeout_s": a.heartbeat_timeout_s,
        },
        "default_behaviour": {"idle_timeout_s": mission.default_behaviour.idle_timeout_s},
    }
    return json.dumps(doc, indent=1)


def _side(tree: Path, repeat: int, mission: Path) -> dict[str, object]:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tree), str(repeat), str(mission)],
        capture_output=True,
        text=True,
        check=True,
        cwd=tree,
    )
    return dict(json.loads(out.stdout.strip().splitlines()[-1]))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", default="d2c7a7a", help="the older commit to compare with")
    parser.add_argument("--rounds", type=int, default=3, help="alternations of the two sides")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per side and round")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from reference_experiments import CAVE, LIBRARY, cave_scenarios

    from missionctl.maps import load_map
    from missionctl.spec import MapSpec

    with tempfile.TemporaryDirectory() as tmp:
        # The scenario is built once, here, and handed to both sides as the same mission file.
        mission = Path(tmp) / "mission.yaml"
        scenario = cave_scenarios(load_map(MapSpec(file=CAVE)))["cave (i)"]
        mission.write_text(_mission_yaml(scenario, CAVE, LIBRARY), encoding="utf-8")
        old = Path(tmp) / "old"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), args.against],
            check=True,
            capture_output=True,
        )
        try:
            times: dict[str, list[float]] = {"this tree": [], args.against: []}
            cpu: dict[str, list[float]] = {"this tree": [], args.against: []}
            result: dict[str, dict[str, object]] = {}
            for _ in range(args.rounds):
                for name, tree in (("this tree", ROOT), (args.against, old)):
                    result[name] = _side(tree, args.repeat, mission)
                    times[name] += list(result[name]["times_s"])  # type: ignore[call-overload]
                    cpu[name] += list(result[name]["cpu_s"])  # type: ignore[call-overload]
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)],
                check=False,
                capture_output=True,
            )
    base = statistics.median(cpu[args.against])
    print(
        "| side | CPU time, median (min) [s] | wall time, median [s] | runs | mission [s] | "
        "rounds | CPU ratio |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, ts in times.items():
        c = cpu[name]
        r = result[name]
        print(
            f"| {name} | {statistics.median(c):.3f} ({min(c):.3f}) | {statistics.median(ts):.3f} | "
            f"{len(ts)} | {r['duration_s']} | {r['rounds']} | {statistics.median(c) / base:.2f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
