"""``validate`` synthesizes every tree a mission would build, and reports what synthesis refuses."""

from __future__ import annotations

from pathlib import Path

from tests.bt.libraries import CYCLE_TEXT, with_diamonds
from tests.conftest import REFERENCE_LIBRARY, CliRun
from tests.spec.helpers import MISSION, write

DIAMONDS = with_diamonds(20)


def test_a_cyclic_library_is_invalid(cli: CliRun, tmp_path: Path) -> None:
    library = write(tmp_path, "lib.yaml", CYCLE_TEXT)
    code, out, _ = cli("validate", str(library))
    assert code == 1
    assert out.splitlines() == [
        f"{library}:36:14: goals.tasks.inspect: cyclic dependency: 'Is flying' -> 'Is armed' -> "
        "'Is flying' (through actions 'Takeoff', 'Arm')",
        f"{library}:37:12: goals.default: cyclic dependency: 'Is flying' -> 'Is armed' -> "
        "'Is flying' (through actions 'Takeoff', 'Arm')",
    ]


def test_a_library_whose_tree_is_too_big_is_invalid_and_its_missions_too(
    cli: CliRun, tmp_path: Path
) -> None:
    # 4 KB of YAML whose task tree would have 15.7 million nodes: reported once, at the
    # library, whether it is validated alone or through a mission that names it.
    library = write(tmp_path, "lib.yaml", DIAMONDS)
    assert len(DIAMONDS) < 4_000
    mission = write(tmp_path, "m.yaml", MISSION.replace(REFERENCE_LIBRARY.as_posix(), "lib.yaml"))
    code, out, _ = cli("validate", "--no-map", str(mission), str(library))
    assert code == 1
    assert out.splitlines() == [
        f"{library}:97:14: goals.tasks.inspect: the tree for goal 'At goal point' would have "
        "15,728,649 nodes (limit 10,000): 'd10' (a subtree of 15,348 nodes) is needed in 1,024 "
        "places, through 'left 11' and 'right 11'"
    ]
    code, _, err = cli("run", str(mission))
    assert code == 1
    assert err.startswith(f"error: {library.resolve()}: the tree for goal 'At goal point' would")
