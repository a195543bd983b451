"""The 5 x 25 cave mission, simulated by this tree and by an older commit in the same run.

The mission is scenario (i) of ``benchmarks/reference_experiments.py`` (5 agents, 25 tasks on
the real LTU cave, ``reactive``), built by this tree's script for both sides. Each side runs in
its own subprocess, with a warm planner (its cost-to-go fields computed by a first, untimed
run), and the sides alternate, so that both see the same machine load; the figures are medians.
The older side is checked out into a temporary git worktree.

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

ROOT = Path(__file__).resolve().parents[1]

#: Run inside each side's tree: prints the wall times of ``repeat`` warm runs as JSON.
_CHILD = r"""
import json, sys, time
sys.path.insert(0, sys.argv[3])  # this tree's benchmarks: the one scenario definition
sys.path.insert(0, sys.argv[1])  # the side's missionctl comes first
from reference_experiments import CAVE, cave_scenarios
from missionctl.maps import load_map
from missionctl.mission import run_mission
from missionctl.planning import Planner
vm = load_map(__import__("missionctl.spec", fromlist=["MapSpec"]).MapSpec(file=CAVE))
mission = cave_scenarios(vm)["cave (i)"]
planner = Planner(vm, mission.map.risk)
first = run_mission(mission, voxel_map=vm, planner=planner)
times = []
for _ in range(int(sys.argv[2])):
    t0 = time.perf_counter()
    report = run_mission(mission, voxel_map=vm, planner=planner)
    times.append(time.perf_counter() - t0)
print(json.dumps({"times_s": times, "duration_s": report.duration_s, "rounds": report.rounds}))
"""


def _side(tree: Path, repeat: int) -> dict[str, object]:
    out = subprocess.run(
        [sys.executable, "-c", _CHILD, str(tree), str(repeat), str(ROOT / "benchmarks")],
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
    with tempfile.TemporaryDirectory() as tmp:
        old = Path(tmp) / "old"
        subprocess.run(
            ["git", "-C", str(ROOT), "worktree", "add", "--detach", str(old), args.against],
            check=True,
            capture_output=True,
        )
        try:
            times: dict[str, list[float]] = {"this tree": [], args.against: []}
            result: dict[str, dict[str, object]] = {}
            for _ in range(args.rounds):
                for name, tree in (("this tree", ROOT), (args.against, old)):
                    result[name] = _side(tree, args.repeat)
                    times[name] += list(result[name]["times_s"])  # type: ignore[call-overload]
        finally:
            subprocess.run(
                ["git", "-C", str(ROOT), "worktree", "remove", "--force", str(old)],
                check=False,
                capture_output=True,
            )
    base = statistics.median(times[args.against])
    print("| side | median wall time [s] | runs | mission duration [s] | rounds | ratio |")
    print("|---|---|---|---|---|---|")
    for name, ts in times.items():
        med = statistics.median(ts)
        r = result[name]
        print(
            f"| {name} | {med:.3f} | {len(ts)} | {r['duration_s']} | {r['rounds']} | "
            f"{med / base:.2f} |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
