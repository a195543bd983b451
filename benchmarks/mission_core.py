"""The 5 x 25 cave mission, simulated by this tree and by an older commit in the same run.

The mission is scenario (i) of ``benchmarks/reference_experiments.py`` (5 agents, 25 tasks on
the real LTU cave, ``reactive``), built once by this tree's script and given to both sides. Each
side runs in its own subprocess, with a warm planner (its cost-to-go fields computed by a first,
untimed run), and the sides alternate, so that both see the same machine load; the figures are
medians. The older side is checked out into a temporary git worktree.

Run: ``python benchmarks/mission_core.py [--against REF] [--rounds N]`` from the repository root
(default REF: ``d2c7a7a``, the commit before coordinator and agents spoke in messages).
"""

from __future__ import annotations

import argparse
import json
import pickle
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Run inside each side's tree: prints the wall times of ``repeat`` warm runs as JSON.
_CHILD = r"""
import json, pickle, sys, time
sys.path.insert(0, sys.argv[1])  # the side's own missionctl
try:
    from missionctl.dry_run import run_mission
except ImportError:  # before the mission core moved the dry run above the vehicles
    from missionctl.mission import run_mission
from missionctl.maps import load_map
from missionctl.planning import Planner
from missionctl.spec import MapSpec
mission = pickle.loads(open(sys.argv[3], "rb").read())
vm = load_map(MapSpec(file=mission.map.file))
planner = Planner(vm, mission.map.risk)
first = run_mission(mission, voxel_map=vm, planner=planner)
times = []
for _ in range(int(sys.argv[2])):
    t0 = time.perf_counter()
    report = run_mission(mission, voxel_map=vm, planner=planner)
    times.append(time.perf_counter() - t0)
print(json.dumps({"times_s": times, "duration_s": report.duration_s, "rounds": report.rounds}))
"""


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
    from reference_experiments import CAVE, cave_scenarios

    from missionctl.maps import load_map
    from missionctl.spec import MapSpec

    with tempfile.TemporaryDirectory() as tmp:
        # The scenario is built once, here, and handed to both sides as the same pickle.
        mission = Path(tmp) / "mission.pickle"
        mission.write_bytes(pickle.dumps(cave_scenarios(load_map(MapSpec(file=CAVE)))["cave (i)"]))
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
                    result[name] = _side(tree, args.repeat, mission)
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
