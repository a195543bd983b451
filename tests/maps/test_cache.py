"""The map cache: imports, generated maps and planner graphs are found again by content, and a
broken entry is rebuilt, never an error."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from missionctl.maps import importers, loading
from missionctl.maps.cache import MapCache, cache_key
from missionctl.maps.loading import cached_map_for, load_map
from missionctl.planning import cache as planning_cache
from missionctl.planning.cache import make_planner
from missionctl.spec.model import FreeSpaceSpec, GeneratorSpec, MapSpec, RiskParams
from tests.maps.scans import drift_network, write_stl


@pytest.fixture
def scan(tmp_path: Path) -> Path:
    return write_stl(tmp_path / "drifts.stl", drift_network().triangles)


@pytest.fixture
def store(tmp_path: Path) -> MapCache:
    return MapCache(tmp_path / "cache")


def no_import(*args: object, **kwargs: object) -> None:
    pytest.fail("imported again instead of using the cache")


def test_a_second_load_comes_from_the_cache(
    scan: Path, store: MapCache, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = MapSpec(file=scan, resolution_m=0.5)
    first = load_map(spec, cache=store)
    assert len(store.entries()) == 1
    monkeypatch.setattr(importers, "import_map", no_import)
    again = load_map(spec, cache=store)
    assert np.array_equal(again.state, first.state)
    assert np.array_equal(again.origin_m, first.origin_m)
    assert again.resolution_m == first.resolution_m
    assert again.labelling == first.labelling
    assert cached_map_for(spec, cache=store) is not None


def test_settings_seeds_and_bytes_are_part_of_the_key(scan: Path, store: MapCache) -> None:
    spec = MapSpec(file=scan, resolution_m=0.5)
    load_map(spec, cache=store)
    assert cached_map_for(MapSpec(file=scan, resolution_m=0.25), cache=store) is None
    high = MapSpec(file=scan, resolution_m=0.5, free_space=FreeSpaceSpec(open_top_height_m=2.0))
    assert cached_map_for(high, cache=store) is None
    assert cached_map_for(spec, [(2.0, 20.0, 1.0)], cache=store) is None
    assert cached_map_for(spec, cache=store) is not None
    # The same path with other content is another map.
    scan.write_bytes(scan.read_bytes()[:-50] + bytes(50))
    assert cached_map_for(spec, cache=store) is None


def test_generated_maps_are_cached_and_npz_files_read_as_they_are(
    tmp_path: Path, store: MapCache, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = MapSpec(generator=GeneratorSpec(type="tunnels", seed=4, size_m=(40.0, 30.0, 6.0)))
    first = load_map(spec, cache=store)
    monkeypatch.setattr(loading, "generate_tunnels", no_import)
    assert np.array_equal(load_map(spec, cache=store).state, first.state)
    monkeypatch.undo()
    path = tmp_path / "m.npz"
    first.save(path)
    before = len(store.entries())
    got = cached_map_for(MapSpec(file=path), cache=store)
    assert got is not None and np.array_equal(got.state, first.state)
    assert len(store.entries()) == before  # nothing to cache for a file read directly


@pytest.mark.parametrize(
    "damage",
    [
        lambda b: b[: len(b) // 2],  # truncated by a crash
        lambda b: b[:100] + bytes(len(b) - 100),  # garbled
        lambda b: b"",  # empty
        lambda b: b"PK\x03\x04" + b"x" * 40,  # a zip header, then nonsense
    ],
    ids=["truncated", "garbled", "empty", "bad-zip"],
)
def test_a_damaged_entry_is_rebuilt(scan: Path, store: MapCache, damage) -> None:  # type: ignore[no-untyped-def]
    spec = MapSpec(file=scan, resolution_m=0.5)
    first = load_map(spec, cache=store)
    (entry,) = store.entries()
    entry.write_bytes(damage(entry.read_bytes()))
    assert cached_map_for(spec, cache=store) is None
    assert not entry.exists()  # removed, so the next load rebuilds it
    again = load_map(spec, cache=store)
    assert np.array_equal(again.state, first.state)
    assert entry.exists()


def test_an_entry_of_another_format_or_key_is_stale(store: MapCache) -> None:
    key = cache_key("x")
    assert store.store("voxels", key, {"a": np.arange(3)})
    assert store.load("voxels", key) is not None
    # Written under one key, found under another name: not this entry.
    other = cache_key("y")
    os.replace(store.path("voxels", key), store.path("voxels", other))
    assert store.load("voxels", other) is None
    assert store.store("voxels", key, {"a": np.arange(3)})
    from missionctl.maps import cache as cache_module

    cache_module_format = cache_module.FORMAT
    try:
        cache_module.FORMAT = cache_module_format + 1
        assert store.load("voxels", key) is None
    finally:
        cache_module.FORMAT = cache_module_format


def test_an_unwritable_cache_costs_time_not_the_command(scan: Path, tmp_path: Path) -> None:
    blocked = tmp_path / "not-a-folder"
    blocked.write_text("a file where the cache folder would be")
    store = MapCache(blocked / "maps")
    vm = load_map(MapSpec(file=scan, resolution_m=0.5), cache=store)
    assert vm.counts()["free"] > 0 and store.entries() == []


def test_prune_drops_the_least_recently_used(store: MapCache) -> None:
    keys = [cache_key(i) for i in range(4)]
    for i, key in enumerate(keys):
        store.store("graph", key, {"a": np.zeros(20_000)})
        os.utime(store.path("graph", key), (1000 + i, 1000 + i))
    store.load("graph", keys[0])  # used just now
    size = store.path("graph", keys[0]).stat().st_size
    store.prune(max_bytes=2 * size)
    assert sorted(p.stem for p in store.entries()) == sorted([keys[0], keys[3]])


def test_the_default_folder_is_the_users_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert MapCache.default().root == tmp_path / "xdg" / "missionctl" / "maps"


def test_the_session_never_uses_the_real_user_cache() -> None:
    home_cache = Path.home() / ".cache"
    assert not MapCache.default().root.is_relative_to(home_cache)


def test_planner_graphs_are_cached_by_the_maps_content(
    store: MapCache, monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = MapSpec(generator=GeneratorSpec(type="tunnels", seed=4, size_m=(40.0, 30.0, 6.0)))
    vm = load_map(spec)
    first = make_planner(vm, RiskParams(), ceiling_m=2.0, cache=store)
    monkeypatch.setattr(planning_cache, "build_graph", no_import)
    # Another load of the same map (a new object): the same content, the same graph.
    again = make_planner(load_map(spec), RiskParams(), ceiling_m=2.0, cache=store)
    for name in ("voxels", "rate"):
        assert np.array_equal(getattr(again.graph, name), getattr(first.graph, name))
    assert (again.graph.matrix != first.graph.matrix).nnz == 0  # type: ignore[attr-defined]
    goal = (20.0, 15.0, 1.5)
    start = tuple(float(c) for c in vm.index_to_world(np.argwhere(vm.state == 0)[0]))
    assert again.length_m(start, goal) == first.length_m(start, goal)
    # Other settings are other graphs.
    monkeypatch.undo()
    other = make_planner(vm, RiskParams(radius_m=3.0), ceiling_m=2.0, cache=store)
    assert not np.array_equal(other.graph.rate, first.graph.rate)
    # A damaged graph entry is rebuilt.
    for entry in store.entries():
        if entry.parent.name == "graph":
            entry.write_bytes(entry.read_bytes()[:200])
    rebuilt = make_planner(vm, RiskParams(), ceiling_m=2.0, cache=store)
    assert np.array_equal(rebuilt.graph.voxels, first.graph.voxels)


def test_cost_to_go_fields_are_kept_with_their_graph(
    store: MapCache, monkeypatch: pytest.MonkeyPatch
) -> None:
    from missionctl.planning import planner as planner_module

    spec = MapSpec(generator=GeneratorSpec(type="tunnels", seed=4, size_m=(40.0, 30.0, 6.0)))
    vm = load_map(spec)
    start, goal = (4.0, 15.0, 1.5), (30.0, 15.0, 1.5)
    first = make_planner(vm, RiskParams(), cache=store)
    path = first.path(start, goal)
    (entry,) = [p for p in store.entries() if p.parent.name == "field"]
    monkeypatch.setattr(planner_module, "compute_field", no_import)
    again = make_planner(load_map(spec), RiskParams(), cache=store)
    assert again.path(start, goal) == path
    # A damaged field is computed again (and a planner without a cache never stores one).
    monkeypatch.undo()
    entry.write_bytes(entry.read_bytes()[:300])
    third = make_planner(vm, RiskParams(), cache=store)
    assert third.path(start, goal) == path
    assert len([p for p in store.entries() if p.parent.name == "field"]) == 1
