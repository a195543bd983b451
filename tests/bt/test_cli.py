"""``missionctl synth``: outputs, files, and exact errors with their exit codes.

Every call goes through :func:`missionctl.cli.main`, the console entry point, so that library
errors take the real path to ``error: <message>`` and exit code 1.
"""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

from missionctl.cli import app
from tests.bt.test_synthesis import REFERENCE_DEFAULT, REFERENCE_TREE
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY

LIB = str(REFERENCE_LIBRARY)


def test_done_when_json_prints_the_reference_tree() -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "missionctl",
            "synth",
            LIB,
            "--goal",
            "At goal point",
            "--format",
            "json",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout) == REFERENCE_TREE


def test_json_flag_and_conjunction(cli) -> None:
    code, out, err = cli("synth", LIB, "--goal", "At home", "-g", "Is landed", "--json")
    assert (code, err) == (0, "")
    assert json.loads(out) == REFERENCE_DEFAULT


def test_text_is_the_default(cli) -> None:
    code, out, _ = cli("synth", LIB, "--goal", "At goal point")
    assert code == 0
    assert out.startswith("? At goal point\n├── (At goal point)\n└── → Follow path\n")


def test_btcpp_and_dot_to_files(cli, tmp_path: Path) -> None:
    xml_file, dot_file = tmp_path / "t.xml", tmp_path / "t.dot"
    code, out, err = cli(
        "synth", LIB, "--goal", "At goal point", "-f", "btcpp", "-o", str(xml_file)
    )
    assert (code, out, err) == (0, "", f"wrote {xml_file}\n")
    root = ET.parse(xml_file).getroot()
    assert root.get("main_tree_to_execute") == "MainTree"
    code, out, _ = cli("synth", LIB, "--goal", "At goal point", "-f", "dot", "-o", str(dot_file))
    assert code == 0
    assert dot_file.read_text().startswith('digraph "MainTree" {')


def test_unexpanded_conditions_are_noted_on_stderr(cli, tmp_path: Path) -> None:
    library = tmp_path / "lib.yaml"
    library.write_text(
        "kind: CapabilityLibrary\nname: cam\nconditions: [{name: Battery ok}]\n"
        "actions:\n  - {name: Shoot, pre: [Battery ok], post: [Photo taken]}\n"
    )
    code, out, err = cli("synth", str(library), "--goal", "Photo taken", "--json")
    assert code == 0
    assert err == "note: unexpanded (sensed) conditions: Battery ok\n"
    assert json.loads(out)["children"][1]["children"][0] == {
        "type": "Condition",
        "name": "Battery ok",
        "children": [],
    }


def test_unknown_goal_exits_1_naming_it(cli) -> None:
    code, out, err = cli("synth", LIB, "--goal", "At gaol point")
    assert (code, out) == (1, "")
    assert err == (
        f"error: {REFERENCE_LIBRARY}: goal 'At gaol point' is not achieved by any action "
        "(did you mean 'At goal point'?)\n"
    )


def test_cycle_exits_1_naming_it(cli, tmp_path: Path) -> None:
    library = tmp_path / "cyclic.yaml"
    library.write_text(
        "kind: CapabilityLibrary\nname: cyclic\nactions:\n"
        "  - {name: Takeoff, pre: [Is armed], post: [Is flying]}\n"
        "  - {name: Arm, pre: [Is flying], post: [Is armed]}\n"
    )
    code, out, err = cli("synth", str(library), "--goal", "Is flying")
    assert (code, out) == (1, "")
    assert err == (
        f"error: {library.resolve()}: cyclic dependency: 'Is flying' -> 'Is armed' -> "
        "'Is flying' (through actions 'Takeoff', 'Arm')\n"
    )


def test_library_without_goal_is_a_usage_error(cli) -> None:
    code, _, err = cli("synth", LIB)
    assert code == 2
    assert "Invalid value for --goal: name the goal condition of a library" in err


def test_mission_without_folder_is_a_usage_error(cli) -> None:
    code, _, err = cli("synth", str(FIELD_DEMO))
    assert code == 2
    assert "Invalid value for -o: a mission needs an output folder" in err


def test_missing_file_exits_1(cli, tmp_path: Path) -> None:
    code, _, err = cli("synth", str(tmp_path / "nope.yaml"), "--goal", "X")
    assert code == 1
    assert err == f"error: {tmp_path / 'nope.yaml'}:1:1: file not found\n"


def test_mission_writes_every_agent_tree_in_every_format(cli, tmp_path: Path) -> None:
    out_dir = tmp_path / "trees"
    code, out, err = cli("synth", str(FIELD_DEMO), "-o", str(out_dir), "--json")
    assert code == 0
    summary = json.loads(out)
    assert summary == json.loads((out_dir / "summary.json").read_text())
    assert [a["agent"] for a in summary["agents"]] == ["uav1", "uav2", "uav3"]
    for agent in summary["agents"]:
        assert [t["tree"] for t in agent["trees"]] == ["task_inspect", "root_inspect", "default"]
        assert [t["tree_id"] for t in agent["trees"]] == [
            "InspectTask",
            "MainTree",
            "DefaultBehaviour",
        ]
        for tree in agent["trees"]:
            suffixes = sorted(Path(f).suffix for f in tree["files"])
            assert suffixes == [".dot", ".json", ".png", ".svg", ".txt", ".xml"]
            for name in tree["files"]:
                assert (out_dir / name).stat().st_size > 0
    uav1 = out_dir / "uav1"
    assert json.loads((uav1 / "task_inspect.json").read_text()) == REFERENCE_TREE
    assert json.loads((uav1 / "default.json").read_text()) == REFERENCE_DEFAULT
    root = json.loads((uav1 / "root_inspect.json").read_text())
    assert root["children"][0]["children"] == [
        {"type": "Condition", "name": "Has task", "children": []},
        REFERENCE_TREE,
    ]
    assert root["children"][1]["children"][0]["name"] == "Idle timeout elapsed"
    assert (uav1 / "task_inspect.png").read_bytes().startswith(b"\x89PNG")
    xml = ET.parse(uav1 / "root_inspect.xml").getroot()
    assert [t.get("ID") for t in xml.findall("BehaviorTree")] == [
        "MainTree",
        "InspectTask",
        "DefaultBehaviour",
        "IsFlyingTree",
        "AtHomeTree",
        "HasHomeLocationTree",
    ]
    assert (
        ET.parse(uav1 / "task_inspect.xml").getroot().get("main_tree_to_execute") == "InspectTask"
    )
    assert err == f"wrote 54 files for 3 agents under {out_dir}\n"


def test_every_synth_option_has_help() -> None:
    import typer.main

    command = typer.main.get_command(app).commands["synth"]  # type: ignore[attr-defined]
    assert command.help
    for param in command.params:
        assert getattr(param, "help", None), param.name


def test_unwritable_output_exits_1(cli, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    code, _, err = cli("synth", LIB, "-g", "At goal point", "-o", str(blocker / "t.json"))
    assert (code, err) == (1, f"error: {blocker / 't.json'}: cannot write: Not a directory\n")
    code, _, err = cli("synth", str(FIELD_DEMO), "-o", str(blocker / "trees"))
    assert (code, err) == (
        1,
        f"error: {blocker / 'trees'}: cannot create folder: Not a directory\n",
    )


def test_alternatives_flag(cli, tmp_path: Path) -> None:
    library = tmp_path / "lib.yaml"
    library.write_text(
        "kind: CapabilityLibrary\nname: alt\nactions:\n"
        "  - {name: Walk, post: [There], cost: 5}\n"
        "  - {name: Fly, post: [There], cost: 2}\n"
    )
    code, out, _ = cli("synth", str(library), "-g", "There", "--alternatives", "--json")
    assert code == 0
    assert [c["name"] for c in json.loads(out)["children"]] == ["There", "Fly", "Walk"]
    code, out, _ = cli("synth", str(library), "-g", "There", "--json")
    assert [c["name"] for c in json.loads(out)["children"]] == ["There", "Fly"]


def test_synth_never_writes_outside_its_folder(tmp_path: Path) -> None:
    # The schema refuses '.' and '..' as agent names; a mission built in code is kept in too.
    import dataclasses

    from missionctl.bt import write_mission_trees
    from missionctl.spec import load_mission

    mission = load_mission(FIELD_DEMO)
    agents = tuple(
        dataclasses.replace(a, name=n)
        for a, n in zip(mission.agents, ["..", ".", "a/b"], strict=True)
    )
    out = tmp_path / "out"
    write_mission_trees(dataclasses.replace(mission, agents=agents), out, renders=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in out.iterdir()) == ["_.", "_..", "a_b", "summary.json"]
