"""Benchmark: ``validate`` with its map check, on the missions of ``examples/`` (generated maps).

Goal: checking every start and task point against a generated map costs little over the
document checks alone (the reference, ``--no-map``, timed in the same run), once the map cache
holds the generated maps; the first run (an empty cache: the maps are generated and stored) is
timed too. Also timed: one point's diagnosis against the LTU cave (a real map), good and bad.

Run: ``python benchmarks/validate.py`` from the repository root. It uses a temporary cache folder
(``XDG_CACHE_HOME``), never the user's.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
CAVE = ROOT / "tests" / "data" / "cave_ltu" / "cave_world1_0p5m.npz"
REPEATS = 7


def median_s(fn: Callable[[], object], repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def interleaved_s(
    a: Callable[[], object], b: Callable[[], object], repeats: int = REPEATS
) -> tuple[float, float]:
    """Medians of ``a`` and ``b`` timed in turns, so that a load change hits both alike."""
    ta, tb = [], []
    for _ in range(repeats):
        ta.append(median_s(a, 1))
        tb.append(median_s(b, 1))
    return statistics.median(ta), statistics.median(tb)


def main() -> int:
    with tempfile.TemporaryDirectory() as cache_home:
        os.environ["XDG_CACHE_HOME"] = cache_home
        from missionctl.maps import VoxelMap, diagnose
        from missionctl.maps.pointcheck import validate_with_map

        def check(**kwargs: bool) -> None:
            report = validate_with_map([EXAMPLES], **kwargs)
            assert report.ok, report.problems

        check(check_map=False)  # imports and the schemas' first load, outside the timings
        t0 = time.perf_counter()
        check()
        cold = time.perf_counter() - t0
        docs_only, warm = interleaved_s(lambda: check(check_map=False), check, repeats=15)
        uncached = median_s(lambda: check(cache=False), repeats=3)
        cave = VoxelMap.load(CAVE)
        diagnose(cave, (0.0, 0.0, 1.0))  # builds the free voxels' KD-tree once
        good = median_s(lambda: diagnose(cave, (-30.0, 0.0, 2.0)), repeats=50)
        bad = median_s(lambda: diagnose(cave, (-30.0, 30.0, 2.0)), repeats=50)  # unknown
    n = len(list(EXAMPLES.rglob("*.yaml")))
    rows = [
        (f"validate {n} missions, --no-map (reference)", docs_only),
        ("validate with the map check, maps in the cache", warm),
        ("validate with the map check, first run (empty cache)", cold),
        ("validate with the map check, --no-cache", uncached),
        ("diagnose one free point, LTU cave", good),
        ("diagnose one point off free space, LTU cave", bad),
    ]
    print(f"load average {os.getloadavg()[0]:.1f}")
    print(f"{'measure':56} {'median':>10}")
    for name, seconds in rows:
        print(f"{name:56} {seconds * 1e3:8.2f} ms")
    print(f"map check over --no-map, cached maps: +{(warm - docs_only) * 1e3:.0f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
