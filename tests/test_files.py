"""Files out: every write is atomic, and no output overwrites an input or another output."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from missionctl.errors import OutputPathError
from missionctl.files import atomic_output, check_outputs, write_atomic
from missionctl.maps import FREE, OCCUPIED, VoxelMap
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY, ROOT, CliRun


def test_an_error_mid_write_leaves_the_old_file_whole(tmp_path: Path) -> None:
    target = write_atomic(tmp_path / "good.json", '{"good": true}\n')
    with pytest.raises(RuntimeError), atomic_output(target) as handle:
        handle.write(b'{"trunc')
        raise RuntimeError("disk full")
    assert target.read_text() == '{"good": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["good.json"]  # no temporary left


def test_a_new_file_gets_the_umask_mode(tmp_path: Path) -> None:
    mask = os.umask(0o022)
    try:
        path = write_atomic(tmp_path / "r.json", "{}")
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644  # not mkstemp's 0600


def room() -> VoxelMap:
    state = np.full((8, 8, 4), OCCUPIED, dtype=np.uint8)
    state[1:7, 1:7, 1:3] = FREE
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)


# Each writer, run with a file-size limit below the size of what it writes, which is what a full
# disk does to it: the write fails with EFBIG mid-file. The good file already there must stay.
WRITERS = {
    "synth -o (text)": (
        "good.json",
        "from missionctl.cli import main; import sys;"
        f"sys.argv = ['missionctl', 'synth', {str(REFERENCE_LIBRARY)!r}, '-g', 'At goal point',"
        " '--format', 'json', '-o', 'good.json']; main()",
    ),
    "report (write_text)": (
        "good.json",
        "from missionctl.report.output import write_text; from pathlib import Path;"
        "write_text(Path('good.json'), 'x' * 100_000, '--report')",
    ),
    "map render (savefig)": (
        "good.png",
        "from missionctl.cli import main; import sys;"
        "sys.argv = ['missionctl', 'map', 'render', 'room.npz', '-o', 'good.png']; main()",
    ),
    "VoxelMap.save (npz)": (
        "good.npz",
        "from missionctl.maps import VoxelMap; import numpy as np;"
        "state = np.random.default_rng(1).integers(0, 3, (90, 90, 90)).astype(np.uint8);"
        "VoxelMap(state, origin_m=(0, 0, 0), resolution_m=1.0).save('good.npz')",
    ),
}


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_a_full_disk_never_truncates_a_good_file(tmp_path: Path, writer: str) -> None:
    name, script = WRITERS[writer]
    room().save(tmp_path / "room.npz")
    good = b"GOOD " * 100  # 500 bytes, a complete file of its own
    (tmp_path / name).write_bytes(good)
    limit = f"import resource; resource.setrlimit(resource.RLIMIT_FSIZE, ({len(good) + 10}, -1))"
    result = subprocess.run(
        [sys.executable, "-c", f"{limit}\n{script}"],
        cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode != 0 and "File too large" in result.stderr, result.stderr
    assert (tmp_path / name).read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted({name, "room.npz"})


def test_an_output_cannot_be_an_input_or_another_output(tmp_path: Path) -> None:
    mission, link = tmp_path / "m.yaml", tmp_path / "link.json"
    mission.write_text("x")
    link.symlink_to(mission)
    with pytest.raises(OutputPathError) as info:
        check_outputs({"--report": link}, {"the mission": mission})
    assert str(info.value) == (
        f"--report {link}: is the mission ({mission}); refusing to overwrite an input"
    )
    with pytest.raises(OutputPathError) as info:
        check_outputs({"--report": tmp_path / "a.png", "--plot": tmp_path / "a.png"}, {})
    assert str(info.value) == (
        f"--plot {tmp_path / 'a.png'}: is also --report; give each output its own file"
    )
    check_outputs({"--report": tmp_path / "r.json", "--plot": None}, {"the mission": mission})


def _mission(tmp_path: Path) -> tuple[Path, Path]:
    library = tmp_path / "lib.yaml"
    library.write_text(REFERENCE_LIBRARY.read_text())
    mission = tmp_path / "m.yaml"
    mission.write_text(
        FIELD_DEMO.read_text().replace("../../capability_libraries/px4_quadrotor.yaml", "lib.yaml")
    )
    return mission, library


def test_run_refuses_to_overwrite_its_mission_or_library(cli: CliRun, tmp_path: Path) -> None:
    mission, library = _mission(tmp_path)
    before = (mission.read_text(), library.read_text())
    code, _, err = cli("run", str(mission), "--report", str(mission))
    assert (code, err) == (
        1,
        f"error: --report {mission}: is the mission ({mission}); refusing to overwrite an input\n",
    )
    code, _, err = cli("run", str(mission), "--report", str(library))
    assert code == 1
    assert err == (
        f"error: --report {library}: is the library of agent 'uav1' ({library.resolve()}); "
        "refusing to overwrite an input\n"
    )
    code, _, err = cli("run", str(mission), "--report", "p.png", "--plot", "p.png")
    assert (code, err) == (
        1,
        "error: --plot p.png: is also --report; give each output its own file\n",
    )
    assert (mission.read_text(), library.read_text()) == before


def test_synth_refuses_to_overwrite_its_library(cli: CliRun, tmp_path: Path) -> None:
    mission, library = _mission(tmp_path)
    code, _, err = cli("synth", str(library), "-g", "At goal point", "-o", str(library))
    assert (code, err) == (
        1,
        f"error: -o {library}: is the library ({library}); refusing to overwrite an input\n",
    )
    # A mission's output folder that holds one of its inputs where a tree would go: nothing
    # is written at all.
    out = tmp_path / "out"
    (out / "uav1").mkdir(parents=True)
    (out / "uav1" / "default.txt").symlink_to(library)
    code, _, err = cli("synth", str(mission), "-o", str(out))
    assert code == 1 and "refusing to overwrite an input" in err
    assert sorted(p.name for p in (out / "uav1").iterdir()) == ["default.txt"]
    assert library.read_text() == REFERENCE_LIBRARY.read_text()
