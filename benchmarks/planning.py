"""Planning benchmark: map import (issue 10), risk field, fields, bids and paths (issue 4).

Run as ``python benchmarks/planning.py`` from the repository root (``--only import`` runs the
import and map-cache parts alone).

Import: a generated open-top STL of 14,306 triangles (``tests/maps/scans.py``: a 160 x 110 m
room-and-pillar panel with 4 m walls; the outer walls cut into strips 110 and 160 m long and
0.33 m tall, the pillars' into 32 rows) is imported at 0.5 m in a child process by today's
importer, and by today's labelling after the sampler of before issue 10
(``benchmarks/reference_sampler.py``) in another, in the same run. Time and peak RSS are the
child's own (``os.wait4``); the two occupied grids are compared voxel by voxel.

Map cache: a mission of 3 agents and 7 tasks on that STL is set up and stepped once in a child
process (``--flight-child``: what ``missionctl run`` does before the mission flies) three times
over one fresh cache folder (``XDG_CACHE_HOME`` of this run); the figure is from the child's
start to the end of its first step. The whole ``missionctl run`` is timed with the cache and with
``--no-cache`` for reference.

Planning maps:

- the LTU cave (``tests/data/cave_ltu/cave_world1_0p5m.npz``, 2.3 M voxels, 75,666 free);
- a generated mine, ``generate_tunnels(seed=1, size_m=(210, 100, 6))``: 1.008 M voxels, 95,357 free.

The reference is a networkx Dijkstra over the same graph (same nodes, same edge costs), in the
same run. networkx needs about a kilobyte per edge, so it runs on the graph of a cropped map
(the first 60 m of the generated mine) and the ratio is taken there; the full-size figure for
networkx is that ratio applied, and is marked as an extrapolation.

Memory is measured in a child process (``--memory-child``), so the figure is the peak of a
process that does nothing else: generate the 1 M-voxel map, build the planner, cache 25 fields.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from missionctl.maps import VoxelMap, generate_tunnels, risk_field  # noqa: E402
from missionctl.planning import Planner  # noqa: E402
from missionctl.planning.field import compute_field  # noqa: E402
from missionctl.spec.model import RiskParams  # noqa: E402

LTU = ROOT / "tests" / "data" / "cave_ltu" / "cave_world1_0p5m.npz"
RISK = RiskParams(radius_m=2.0, unknown_cost=10.0, distance_cost=1.0)
GEN_SIZE_M = (210.0, 100.0, 6.0)


def timed(fn: Callable[[], object], repeats: int) -> list[float]:
    """Wall-clock seconds of each of ``repeats`` calls."""
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def free_points(vm: VoxelMap, n: int, rng: np.random.Generator) -> np.ndarray:
    cells = np.argwhere(vm.state == 0)
    return vm.index_to_world(cells[rng.choice(len(cells), n, replace=False)])


def networkx_ratio(rng: np.random.Generator) -> tuple[int, float, float]:
    """Nodes, our field time and networkx time [s] for one single-source search on a crop."""
    import networkx as nx

    crop = generate_tunnels(seed=1, size_m=(60.0, 100.0, 6.0))
    planner = Planner(crop, RISK)
    graph = nx.from_scipy_sparse_array(planner.graph.matrix)
    goals = rng.choice(planner.graph.n_nodes, 3, replace=False)
    ours = statistics.median(timed(lambda: compute_field(planner.graph, int(goals[0])), 5))
    theirs = []
    for g in goals:
        t0 = time.perf_counter()
        ref = nx.single_source_dijkstra_path_length(graph, int(g))
        theirs.append(time.perf_counter() - t0)
        field = compute_field(planner.graph, int(g))
        reached = np.array(list(ref.keys()))
        values = np.array(list(ref.values()))
        assert np.allclose(field.cost[reached], values, rtol=1e-5), "networkx disagrees"
    return planner.graph.n_nodes, ours, statistics.median(theirs)


def memory_child() -> None:
    """Peak memory of: 1 M-voxel map, planner, 25 cached fields (prints two numbers)."""
    tracemalloc.start()
    vm = generate_tunnels(seed=1, size_m=GEN_SIZE_M)
    planner = Planner(vm, RISK)
    rng = np.random.default_rng(5)
    for goal in free_points(vm, 25, rng):
        planner.field(goal)
    assert planner.cached_fields == 25
    _, peak = tracemalloc.get_traced_memory()
    rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(f"{peak} {rss_kib * 1024}")


IMPORT_RES_M = 0.5


def import_child(which: str, stl: str, out: str) -> None:
    """Import ``stl`` with today's importer (``new``) or the old sampler (``old``); print time."""
    from missionctl.maps import OCCUPIED
    from missionctl.maps.importers import import_map

    t0 = time.perf_counter()
    if which == "new":
        vm = import_map(Path(stl), resolution_m=IMPORT_RES_M)
        occupied = vm.state == OCCUPIED
    else:
        from benchmarks.reference_sampler import sample_triangles
        from missionctl.maps.labelling import label_free_space
        from missionctl.maps.sampling import grid_for_bounds, occupied_from_points
        from missionctl.maps.surface import read_mesh

        vertices, triangles = read_mesh(Path(stl))
        origin, dims = grid_for_bounds(vertices.min(0), vertices.max(0), IMPORT_RES_M, 3)
        shape = (int(dims[0]), int(dims[1]), int(dims[2]))
        points = sample_triangles(vertices, triangles, IMPORT_RES_M / 4)
        occupied = occupied_from_points(points, origin, shape, IMPORT_RES_M)
        del points
        vm = label_free_space(occupied, origin_m=origin, resolution_m=IMPORT_RES_M)
    elapsed = time.perf_counter() - t0
    np.save(out, occupied)
    print(f"{elapsed} {vm.counts()['free']}")


def _child(args: list[str]) -> tuple[str, float]:
    """Run this script with ``args`` in a child; its stdout and its own peak RSS [bytes]."""
    with tempfile.TemporaryFile() as out:
        proc = subprocess.Popen([sys.executable, __file__, *args], stdout=out)
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        if proc.returncode != 0:
            raise RuntimeError(f"child {args} exited {proc.returncode}")
        out.seek(0)
        return out.read().decode(), usage.ru_maxrss * 1024.0


def import_rows(row: Callable[[str, str, str, str, bool | None], None]) -> None:
    """Today's importer against the sampler of before issue 10, each in its own process."""
    from missionctl.maps.sampling import triangle_segments
    from tests.maps.scans import room_and_pillar, write_stl

    scan = room_and_pillar(
        size_m=(160.0, 110.0),
        pillar_m=6.0,
        spacing_m=16.0,
        wall_height_m=4.0,
        strips=12,
        pillar_strips=32,
    )
    tris = scan.triangles
    edges = np.linalg.norm(tris - np.roll(tris, 1, axis=1), axis=2).max(axis=1)
    flat = np.arange(3 * len(tris)).reshape(-1, 3)
    _, _, steps = triangle_segments(tris.reshape(-1, 3), flat, IMPORT_RES_M / 4)
    old_points = float(
        (
            ((np.maximum(1, np.ceil(edges / (IMPORT_RES_M / 4)))) + 1)
            * (np.maximum(1, np.ceil(edges / (IMPORT_RES_M / 4))) + 2)
            / 2
        ).sum()
    )
    where = f"{len(tris):,} triangles, {int((edges >= 100).sum())} of them >= 100 m long"
    with tempfile.TemporaryDirectory() as tmp:
        stl = write_stl(Path(tmp) / "panel.stl", tris)
        results = {}
        for which in ("new", "old"):
            grid = str(Path(tmp) / f"{which}.npy")
            text, rss = _child(["--import-child", which, str(stl), grid])
            seconds, free = text.split()
            results[which] = (float(seconds), rss, int(free), np.load(grid))
    new_s, new_rss, new_free, new_occ = results["new"]
    old_s, old_rss, old_free, old_occ = results["old"]
    row(
        "import at 0.5 m (today)",
        where,
        "<= 10 s, <= 1 GB RSS",
        f"{new_s:.2f} s, {new_rss / 2**20:.0f} MiB max RSS, {(steps + 1).sum() / 1e6:.1f} M "
        f"samples, {new_free:,} free",
        new_s <= 10.0 and new_rss <= 2**30,
    )
    row(
        "reference: import with the sampler before issue 10",
        where,
        "-",
        f"{old_s:.2f} s, {old_rss / 2**20:.0f} MiB max RSS, {old_points / 1e6:.1f} M samples, "
        f"{old_free:,} free: {old_s / new_s:.1f}x the time, {old_rss / new_rss:.1f}x the memory",
        None,
    )
    same = np.logical_and(new_occ, old_occ).sum() / np.logical_or(new_occ, old_occ).sum()
    row("occupied voxels, today vs reference", where, "-", f"overlap {same:.4f}", None)


def flight_child(mission_path: str) -> None:
    """What ``missionctl run`` does up to its first step, with the map cache; print the time."""
    from missionctl.dry_run import dry_run
    from missionctl.maps.cache import MapCache
    from missionctl.maps.loading import load_mission_map
    from missionctl.spec import load_mission

    mission = load_mission(mission_path)
    cache = MapCache.default()
    grid = load_mission_map(mission, cache=cache)
    run = dry_run(mission, voxel_map=grid, cache=cache)
    run.step()  # the first auction round: the agents are given their tasks and take off
    print(time.time())


def second_run_rows(row: Callable[[str, str, str, str, bool | None], None]) -> None:
    """The second run of an STL mission, from process start to its first step, with the cache."""
    import yaml

    from tests.maps.scans import room_and_pillar, write_stl

    scan = room_and_pillar(
        size_m=(160.0, 110.0),
        pillar_m=6.0,
        spacing_m=16.0,
        wall_height_m=4.0,
        strips=12,
        pillar_strips=32,
    )
    library = ROOT / "capability_libraries" / "px4_quadrotor.yaml"
    points = [(40, 40), (80, 24), (120, 56), (150, 100), (24, 90), (100, 90), (150, 8)]
    doc = {
        "kind": "Mission",
        "name": "panel",
        "map": {"file": "panel.stl", "resolution_m": IMPORT_RES_M},
        "agents": [
            {
                "name": f"a{i}",
                "library": str(library),
                "start_m": [5.0, 5.0 + 3 * i, 0.5],
                "speed_mps": 2.0,
            }
            for i in range(3)
        ],
        "tasks": [
            {"id": f"T{j}", "location_m": [x, y, 1.5], "dwell_s": 5}
            for j, (x, y) in enumerate(points)
        ],
    }
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        write_stl(folder / "panel.stl", scan.triangles)
        mission = folder / "mission.yaml"
        mission.write_text(yaml.safe_dump(doc, sort_keys=False))
        # Never the user's cache: a folder of this run's own.
        env = {**os.environ, "XDG_CACHE_HOME": str(folder / "cache")}
        starts = []
        for _ in range(3):
            t0 = time.time()
            out = subprocess.run(
                [sys.executable, __file__, "--flight-child", str(mission)],
                env=env,
                capture_output=True,
                text=True,
                check=True,
            )
            starts.append(float(out.stdout.split()[-1]) - t0)
        cli = [sys.executable, "-m", "missionctl", "run", str(mission)]
        walls = {}
        for name, extra in (("cached", []), ("--no-cache", ["--no-cache"])):
            t0 = time.perf_counter()
            subprocess.run([*cli, *extra], env=env, capture_output=True, check=True)
            walls[name] = time.perf_counter() - t0
    where = f"{len(scan.triangles):,}-triangle STL, 3 agents, 7 tasks"
    row(
        "second run of an STL mission: start to first step",
        where,
        "<= 2 s",
        f"{starts[1]:.2f} s, third {starts[2]:.2f} s (first run, importing: {starts[0]:.2f} s)",
        starts[1] <= 2.0,
    )
    row(
        "reference: the whole `missionctl run`, cached vs --no-cache",
        where,
        "-",
        f"{walls['cached']:.2f} s vs {walls['--no-cache']:.2f} s",
        None,
    )


def main(only: str | None = None) -> None:
    rng = np.random.default_rng(1)
    rows: list[tuple[str, str, str, str, str]] = []

    def row(measure: str, where: str, goal: str, value: str, ok: bool | None) -> None:
        rows.append((measure, where, goal, value, "" if ok is None else ("yes" if ok else "NO")))

    # The second run first: the old sampler's child takes 6 GB, and what it evicts from the page
    # cache (Python's own libraries) a user's consecutive runs would find there.
    second_run_rows(row)
    import_rows(row)
    if only == "import":
        print_rows(rows)
        return

    gen = generate_tunnels(seed=1, size_m=GEN_SIZE_M)
    ltu = VoxelMap.load(LTU)
    maps = {
        f"generated {gen.state.size / 1e6:.2f} M voxels": gen,
        f"LTU cave {ltu.state.size / 1e6:.2f} M voxels": ltu,
    }
    for name, vm in maps.items():
        t = statistics.median(timed(lambda vm=vm: risk_field(vm, RISK), 5))
        goal_ok = t <= 0.2 if vm is gen else None
        row("risk field", name, "<= 0.2 s at 1 M voxels", f"{t * 1e3:.0f} ms", goal_ok)

    fields: dict[str, float] = {}
    planners: dict[str, Planner] = {}
    for name, vm in maps.items():
        t0 = time.perf_counter()
        planner = Planner(vm, RISK)
        build = time.perf_counter() - t0
        planners[name] = planner
        n = planner.graph.n_nodes
        row("planner build (risk + graph)", name, "-", f"{build * 1e3:.0f} ms, {n:,} nodes", None)
        goals = rng.choice(n, 7, replace=False)
        compute_field(planner.graph, int(goals[0]))  # warm-up
        graph = planner.graph
        times = [timed(lambda g=g, gr=graph: compute_field(gr, int(g)), 1)[0] for g in goals[1:]]
        t = statistics.median(times)
        fields[name] = t
        row(
            "one cost-to-go field",
            f"{name}, {n:,} nodes",
            "<= 0.1 s at 100 k",
            f"{t * 1e3:.0f} ms",
            t <= 0.1,
        )

    # Bids: 50 agents x 500 tasks from cached fields, on the field-demo-sized mine (500 fields of
    # the big maps would need 0.5 GB of cache; a lookup costs the same on any map size).
    demo = generate_tunnels(seed=7)
    demo_planner = Planner(demo, RISK)
    agents = free_points(demo, 50, rng)
    tasks = free_points(demo, 500, rng)
    for goal in tasks:
        demo_planner.field(goal)
    bid_times = timed(lambda: demo_planner.length_matrix_m(agents, tasks), 7)
    t_bids = statistics.median(bid_times)
    bids = demo_planner.length_matrix_m(agents, tasks)
    assert bids.shape == (50, 500) and np.isfinite(bids).all()
    row(
        "bids 50 agents x 500 tasks, cached fields",
        "field demo mine, 27,629 nodes",
        "<= 10 ms",
        f"{t_bids * 1e3:.2f} ms",
        t_bids <= 0.01,
    )

    # One path, extracted from a cached field and simplified.
    for name, planner in planners.items():
        vm = planner.voxel_map
        goal = free_points(vm, 1, rng)[0]
        planner.field(goal)
        starts = free_points(vm, 40, rng)
        reachable = [s for s in starts if np.isfinite(planner.lengths_m(s[None, :], goal)[0])]
        times = [timed(lambda s=s, p=planner, g=goal: p.path(s, g), 1)[0] for s in reachable]
        t = statistics.median(times)
        lengths = [planner.path(s, goal).length_m for s in reachable]
        row(
            "one path, extracted + simplified",
            f"{name}, median {statistics.median(lengths):.0f} m",
            "<= 5 ms",
            f"{t * 1e3:.2f} ms (max {max(times) * 1e3:.2f})",
            t <= 0.005,
        )

    child = subprocess.run(
        [sys.executable, __file__, "--memory-child"], capture_output=True, text=True, check=True
    )
    traced, rss = (int(v) for v in child.stdout.split())
    row(
        "peak memory, 1 M voxels + 25 cached fields",
        "generated, child process",
        "<= 0.5 GB",
        f"{rss / 2**20:.0f} MiB max RSS ({traced / 2**20:.0f} MiB traced by tracemalloc)",
        rss <= 0.5 * 2**30,
    )

    n_crop, ours, theirs = networkx_ratio(rng)
    row(
        "reference: networkx Dijkstra, one field",
        f"60 m crop, {n_crop:,} nodes",
        "-",
        f"{theirs * 1e3:.0f} ms vs ours {ours * 1e3:.1f} ms: {theirs / ours:.0f}x",
        None,
    )
    big = next(iter(fields))
    row(
        "reference: networkx, one field (extrapolated)",
        big,
        "-",
        f"~{fields[big] * theirs / ours:.1f} s vs ours {fields[big] * 1e3:.0f} ms",
        None,
    )
    per_bid = theirs * planners[big].graph.n_nodes / n_crop
    row(
        "reference: one search per bid (D+* style), 50 x 500",
        big,
        "-",
        f"~{per_bid * 25000 / 3600:.1f} h with networkx (extrapolated) vs {t_bids * 1e3:.2f} ms",
        None,
    )

    print_rows(rows)


def print_rows(rows: list[tuple[str, str, str, str, str]]) -> None:
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    header = ("measure", "map", "goal", "measured", "met")
    widths = [max(w, len(h)) for w, h in zip(widths, header, strict=True)]
    print("| " + " | ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + " |")
    print("|" + "|".join("-" * (w + 2) for w in widths) + "|")
    for r in rows:
        print("| " + " | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) + " |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--memory-child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--import-child", nargs=3, help=argparse.SUPPRESS)
    parser.add_argument("--flight-child", help=argparse.SUPPRESS)
    parser.add_argument(
        "--only", choices=["import"], help="Run only the import and map-cache part."
    )
    args = parser.parse_args()
    if args.memory_child:
        memory_child()
    elif args.import_child:
        import_child(*args.import_child)
    elif args.flight_child:
        flight_child(args.flight_child)
    else:
        main(args.only)
