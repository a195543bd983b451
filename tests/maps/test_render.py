"""Renders: formats by suffix, the cropped view, the metre grid, the legend, the JSON summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from missionctl.maps import FREE, OCCUPIED, UNKNOWN, VoxelMap
from missionctl.maps.render import COLOURS, grid_step_m, view_box
from tests.conftest import FIELD_DEMO, CliRun
from tests.maps.test_diagnosis import ROOM


def padded_room() -> VoxelMap:
    """ROOM (10 x 10 m) in a 40 x 30 m bounding box of unknown space, as a scan's box often is."""
    state = np.full((80, 60, 10), UNKNOWN, dtype=np.uint8)
    state[20:40, 30:50, :] = ROOM.state
    return VoxelMap(state, origin_m=(-10.0, -15.0, 0.0), resolution_m=0.5)


MAGIC = {".png": b"\x89PNG", ".svg": b"<?xml", ".pdf": b"%PDF"}


@pytest.mark.parametrize("suffix", sorted(MAGIC))
def test_the_suffix_picks_the_format(cli: CliRun, tmp_path: Path, suffix: str) -> None:
    padded_room().save(tmp_path / "m.npz")
    out = tmp_path / f"top{suffix}"
    code, stdout, err = cli("map", "render", str(tmp_path / "m.npz"), "-o", str(out), "--json")
    assert (code, err) == (0, f"wrote {out}\n")
    assert out.read_bytes()[: len(MAGIC[suffix])] == MAGIC[suffix]
    doc = json.loads(stdout)
    assert doc["format"] == suffix[1:] and doc["output"] == str(out)


def test_crop_shows_the_free_space_with_a_margin(cli: CliRun, tmp_path: Path) -> None:
    padded_room().save(tmp_path / "m.npz")
    args = ("map", "render", str(tmp_path / "m.npz"), "-o", str(tmp_path / "t.png"), "--json")
    whole = json.loads(cli(*args)[1])
    cropped = json.loads(cli(*args, "--crop")[1])
    assert whole["view_m"] == [-10.25, 29.75, -15.25, 14.75]
    # Free voxels are centred from 0.5 to 9 m (x) and 0.5 to 9 m (y) in the room; 3 m margin.
    assert cropped["view_m"] == [-2.75, 12.25, -2.75, 12.25]
    assert whole["legend"] == ["free", "unknown", "rock"]
    assert (whole["grid_m"], cropped["grid_m"]) == (5.0, 2.0)


def test_a_mission_is_drawn_with_its_starts_and_tasks(cli: CliRun, tmp_path: Path) -> None:
    out = tmp_path / "field.png"
    code, stdout, _ = cli("map", "render", str(FIELD_DEMO), "-o", str(out), "--crop", "--json")
    assert code == 0
    doc = json.loads(stdout)
    assert doc["legend"] == ["free", "rock", "start", "task", "operator-added task"]


def test_view_box_keeps_points_outside_the_free_space() -> None:
    x0, x1, y0, y1 = view_box(padded_room(), [(20.0, -10.0, 1.0)], margin_m=1.0)
    assert (x0, x1, y0, y1) == (-0.75, 21.0, -11.0, 10.25)


def test_grid_steps() -> None:
    assert [grid_step_m(e) for e in (5, 12, 13, 30, 60, 110, 250, 500, 1200)] == [
        1,
        1,
        2,
        5,
        5,
        10,
        50,
        50,
        100,
    ]


def test_free_and_unknown_are_far_apart_in_colour() -> None:
    gap = np.abs(np.subtract(COLOURS[FREE], COLOURS[UNKNOWN])).sum()
    assert gap > 0.4 and np.abs(np.subtract(COLOURS[OCCUPIED], COLOURS[UNKNOWN])).sum() > 0.8
