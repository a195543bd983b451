"""A generator of hostile inputs: each case is files in a folder and a ``missionctl`` command.

Every case must end within its time, under the driver's 2 GB, with its exit code (0 or 1), one
message naming the problem, and no traceback. The documents are built from the canonical
mission and library, so that each is hostile in one way only.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tests.bt.libraries import with_chain, with_diamonds
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY
from tests.maps.hostile_maps import HOSTILE_MAPS
from tests.maps.hostile_maps import make as make_map

MISSION_TEXT = FIELD_DEMO.read_text().replace(
    "../../capability_libraries/px4_quadrotor.yaml", REFERENCE_LIBRARY.as_posix()
)
#: The first agent's speed, after which its other numbers go.
SPEED = "    speed_mps: 1.0\n"


@dataclass(frozen=True)
class Case:
    """``argv`` must exit ``exit`` within ``timeout_s``; with exit 1, one message holding
    ``message``."""

    argv: tuple[str, ...]
    exit: int
    message: str
    timeout_s: float = 30.0


def laughs(depth: int, width: int = 9) -> str:
    """A "billion laughs": each anchor is a list of ``width`` aliases of the one before."""
    lines = ['l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, depth):
        lines.append(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]")
    return "\n".join(lines) + "\n"


def compact_laughs() -> str:
    """The issue's 400-byte billion laughs: 9 levels of 9 aliases, 9^9 values expanded."""
    names = "abcdefghi"
    lines = ["kind: Mission", "a: &a [1,1,1,1,1,1,1,1,1]"]
    lines += [f"{n}: &{n} [{','.join([f'*{names[k]}'] * 9)}]" for k, n in enumerate(names[1:])]
    text = "\n".join(lines) + "\n"
    assert len(text) <= 400, len(text)
    return text


def yaml_documents() -> dict[str, tuple[str | bytes, str]]:
    """Hostile document text -> the message it must give (exit 1)."""
    agents_at = MISSION_TEXT.index("agents:")
    return {
        "billion_laughs_400_bytes": (compact_laughs(), "document too large"),
        "billion_laughs": (
            "kind: Mission\nname: m\n" + laughs(9).replace("l0:", "description: x\nl0:", 1),
            "document too large: more than 1,000,000 values with its aliases expanded",
        ),
        # The bomb under a known field, so that a walk of the data would meet it.
        "laughs_in_tasks": (
            MISSION_TEXT[:agents_at].replace("description:", "x: &l0 [1, 1, 1, 1, 1, 1, 1, 1]\n#")
            + "".join(f"x{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 8)}]\n" for i in range(1, 9))
            + MISSION_TEXT[agents_at:].replace("tasks:\n", "tasks: *l8\nignored:\n"),
            "document too large",
        ),
        "merge_key_bomb": (
            "kind: Mission\nname: m\n"
            + "b0: &b0 {a0: 1, a1: 1, a2: 1, a3: 1, a4: 1, a5: 1, a6: 1, a7: 1}\n"
            + "".join(
                f"b{i}: &b{i} {{<<: *b{i - 1}, x{i}: [{', '.join([f'*b{i - 1}'] * 8)}]}}\n"
                for i in range(1, 9)
            ),
            "document too large",
        ),
        "self_alias": ("kind: Mission\nself: &s [*s]\n", "alias '*s' is inside the value"),
        "self_alias_mapping": ("kind: Mission\nm: &m {a: {b: *m}}\n", "alias '*m' is inside"),
        "self_merge": ("kind: Mission\nm: &m {<<: *m}\n", "alias '*m' is inside"),
        "deep_flow": ("a: " + "[" * 100_000 + "]" * 100_000 + "\n", "nested deeper than 64"),
        "deep_block": (
            "".join(f"{'  ' * i}k{i}:\n" for i in range(300)) + "  " * 300 + "v\n",
            "nested deeper than 64",
        ),
        "too_large": (
            "kind: Mission\n" + "#" * 79 + "\n" * 1 + ("# padding\n" * 430_000),
            "file is larger than the limit of 4 MiB",
        ),
        "many_unknown_keys": (
            MISSION_TEXT + "".join(f"junk_{i}: {i}\n" for i in range(2_000)),
            "unknown field 'junk_0'",
        ),
        # What held before issue 17, and must keep holding.
        "python_object_tag": (
            'kind: Mission\nname: !!python/object/apply:os.system ["echo pwned"]\n',
            "could not determine a constructor for the tag",
        ),
        "duplicate_key": ("kind: Mission\nname: a\nname: b\n", "duplicate key 'name'"),
        "duplicate_key_through_merge": (
            "kind: Mission\nd: &d {name: a}\n<<: *d\nname: b\n",
            "duplicate key 'name' (first defined at line 2)",
        ),
        "not_utf8": (b"kind: Mission\nname: \xff\n", "not a text file (not valid UTF-8)"),
        "binary": (b"\x7fELF\x00\x00\x00", "not a text file (binary content)"),
    }


def yaml_cases(folder: Path) -> dict[str, Case]:
    """The hostile documents through ``validate``, and odd files through every reader."""
    cases: dict[str, Case] = {}
    for name, (text, message) in yaml_documents().items():
        path = folder / f"{name}.yaml"
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text, encoding="utf-8")
        cases[f"validate-{name}"] = Case(("validate", "--no-map", str(path)), 1, message)
    # Everything that reads a file is given a pipe, a device and a folder, by name.
    fifo = folder / "pipe.yaml"
    os.mkfifo(fifo)
    zero = folder / "zero.yaml"
    zero.symlink_to("/dev/zero")
    odd = {
        "fifo": (fifo, "is a named pipe (FIFO), not a regular file"),
        "dev_zero": (Path("/dev/zero"), "is a character device, not a regular file"),
        "symlink_to_dev_zero": (zero, "is a character device, not a regular file"),
        "directory": (folder, "is a directory, not a file"),
    }
    (folder / "maps").mkdir()
    for kind, (path, message) in odd.items():
        p = str(path)
        if kind != "directory":  # validate takes folders
            cases[f"validate-{kind}"] = Case(("validate", p), 1, message)
        cases[f"synth-{kind}"] = Case(("synth", p, "-g", "At goal point"), 1, message)
        cases[f"run-{kind}"] = Case(("run", p), 1, message)
        cases[f"plan-{kind}"] = Case(("plan", p), 1, message)
        cases[f"emulate_faults-{kind}"] = Case(("emulate", "--faults", p), 1, message)
        cases[f"map_info-{kind}"] = Case(("map", "info", p), 1, message)
        cases[f"report_journal-{kind}"] = Case(("report", "--journal", p), 1, message)
        cases[f"serve-{kind}"] = Case(("serve", p), 1, message)
        out = str(folder / f"from_{kind}")
        cases[f"map_import-{kind}"] = Case(
            ("map", "import", p, "-o", f"{out}.npz", "-r", "1"), 1, message
        )
        cases[f"map_render-{kind}"] = Case(("map", "render", p, "-o", f"{out}.png"), 1, message)
        cases[f"map_query-{kind}"] = Case(("map", "query", p, "1,1,1"), 1, message)
        cases[f"map_points-{kind}"] = Case(("map", "points", p, "--count", "3"), 1, message)
        # As the files a mission names.
        as_library = folder / f"library_{kind}.yaml"
        as_library.write_text(MISSION_TEXT.replace(REFERENCE_LIBRARY.as_posix(), p, 1))
        cases[f"validate-library-{kind}"] = Case(
            ("validate", "--no-map", str(as_library)), 1, f"agents[0].library: '{p}' {message}"
        )
        map_file = folder / "maps" / f"{kind}.npz"
        if kind != "directory":
            map_file.symlink_to(path)
        else:
            map_file.mkdir()
        as_map = folder / f"map_{kind}.yaml"
        as_map.write_text(
            MISSION_TEXT.replace(
                "  generator: {type: tunnels, seed: 7, size_m: [120, 60, 8], resolution_m: 0.5}",
                f"  file: {map_file}",
            )
        )
        cases[f"validate-map-{kind}"] = Case(("validate", str(as_map)), 1, "map.file: '")
        cases[f"run-map-{kind}"] = Case(("run", str(as_map)), 1, "map.file: '")
    cases.update(name_and_output_cases(folder))
    # Fault files take the same YAML under the same limits, and the same rule for numbers.
    for name in ("billion_laughs", "self_alias", "deep_flow"):
        text, message = yaml_documents()[name]
        path = folder / f"faults_{name}.yaml"
        path.write_text(str(text).replace("kind: Mission\n", ""), encoding="utf-8")
        cases[f"emulate_faults-{name}"] = Case(("emulate", "--faults", str(path)), 1, message)
    for name, text, message in (
        ("nan_delay", "vehicles: {1: {delay_out_s: .nan}}\n", "must be a finite number, got .nan"),
        ("boolean_probability", "all: {loss_in: true}\n", "must be a probability in [0, 1]"),
        ("boolean_count", "all: {ack_lost: true}\n", "must be a count from 0"),
        # JSON's NaN and Infinity are no JSON, and no fault value.
        ("json_nan.json", '{"all": {"delay_out_s": NaN}}', "not valid JSON: NaN is not a number"),
        ("json_boolean.json", '{"vehicles": {"1": {"loss_in": true}}}', "got True"),
        ("json_same_vehicle.json", '{"vehicles": {"1": {}, "01": {}}}', "is given twice"),
    ):
        path = folder / (name if name.endswith(".json") else f"faults_{name}.yaml")
        name = name.removesuffix(".json")
        path.write_text(text)
        cases[f"emulate_faults-{name}"] = Case(("emulate", "--faults", str(path)), 1, message)
    # What must keep working: anchors and merge keys within the limit (a merged key may not be
    # written again: that is a duplicate key).
    shared = MISSION_TEXT.replace("    speed_mps: 1.0\n", "    <<: &fast {speed_mps: 1.0}\n", 1)
    shared = shared.replace("    speed_mps: 1.0\n", "    <<: *fast\n")
    assert shared.count("*fast") == 2
    (folder / "anchors.yaml").write_text(shared)
    cases["validate-anchors_and_merge_keys"] = Case(
        ("validate", "--no-map", str(folder / "anchors.yaml")), 0, ""
    )
    cases.update(number_cases(folder))
    cases.update(tree_cases(folder))
    cases.update(map_cases(folder))
    return cases


def map_cases(folder: Path) -> dict[str, Case]:
    """Crafted map files (``tests/maps/hostile_maps.py``) through ``map import`` (``map info``
    for voxel maps and OctoMaps) and as a mission's map: refused before they take memory."""
    maps = folder / "hostile_maps"
    maps.mkdir()
    cases: dict[str, Case] = {}
    for name in HOSTILE_MAPS:
        path, message, resolution_m = make_map(name, maps)
        if resolution_m is None:
            cases[f"map_info-{name}"] = Case(("map", "info", str(path)), 1, message)
        else:
            out = str(maps / f"{name}_out.npz")
            argv = ("map", "import", str(path), "-o", out, "-r", f"{resolution_m:g}")
            cases[f"map_import-{name}"] = Case(argv, 1, message)
        mission = folder / f"map_mission_{name}.yaml"
        map_text = f"  file: {path}"
        if resolution_m is not None:
            map_text += f"\n  resolution_m: {resolution_m:g}"
        mission.write_text(
            MISSION_TEXT.replace(
                "  generator: {type: tunnels, seed: 7, size_m: [120, 60, 8], resolution_m: 0.5}",
                map_text,
            )
        )
        cases[f"run-map-{name}"] = Case(("run", str(mission)), 1, message)
    # Generators within the schema that once needed 5+ GB, or (coarser than the map) a list of
    # 1e306 cross-cuts.
    for name, generator, message in (
        ("fine", "resolution_m: 0.01", "would have 57,600,000,000 voxels (limit 100,000,000)"),
        (
            "coarse",
            "resolution_m: 1000",
            "fewer than 4 voxels; use a finer resolution (at most 2 m)",
        ),
    ):
        mission = folder / f"generator_{name}.yaml"
        mission.write_text(MISSION_TEXT.replace("resolution_m: 0.5}", f"{generator}}}", 1))
        cases[f"run-generator_{name}"] = Case(("run", str(mission)), 1, message)
    return cases


def number_cases(folder: Path) -> dict[str, Case]:
    """Numbers that are not numbers, through validate and run: refused before anything runs."""
    edits = {
        "nan_priority": ("dwell_s: 10}", "dwell_s: 10, priority: .nan}", "must be a finite number"),
        "inf_rate": ("rate_hz: 0.2", "rate_hz: .inf", "must be a finite number"),
        "huge_rate": ("rate_hz: 0.2", "rate_hz: 1.0e+308", "must be at most 10"),
        "huge_integer": ("seed: 7", "seed: " + "9" * 400, "an integer of 400 digits"),
        "nan_speed": ("speed_mps: 1.0", "speed_mps: .nan", "must be a finite number"),
        "inf_idle": ("idle_timeout_s: 20", "idle_timeout_s: .inf", "must be a finite number"),
        "nan_added_at": ("added_at_s: 116", "added_at_s: .nan", "must be a finite number"),
        "nan_dwell": ("dwell_s: 10}", "dwell_s: .nan}", "must be a finite number"),
        "inf_heartbeat": ("heartbeat_timeout_s: 5", "heartbeat_timeout_s: .inf", "finite number"),
        "nan_cost_scale": (SPEED, f"{SPEED}    cost_scale: .nan\n", "must be a finite number"),
        "nan_vertical": (SPEED, f"{SPEED}    vertical_speed_mps: .nan\n", "finite number"),
        "inf_takeoff": (SPEED, f"{SPEED}    takeoff_height_m: .inf\n", "must be a finite number"),
        "boolean_dwell": ("dwell_s: 10}", "dwell_s: true}", "expected a number, got boolean"),
    }
    cases: dict[str, Case] = {}
    for name, (old, new, message) in edits.items():
        path = folder / f"number_{name}.yaml"
        assert old in MISSION_TEXT, old
        path.write_text(MISSION_TEXT.replace(old, new, 1))
        cases[f"validate-{name}"] = Case(("validate", "--no-map", str(path)), 1, message)
        cases[f"run-{name}"] = Case(("run", str(path)), 1, message)
    flags = {
        "fail": ("--fail", "uav1@" + "9" * 400, "must be a finite number"),
        "comm_loss": ("--comm-loss", "uav1@1-9999999", "must be at most 1000000"),
    }
    for name, (flag, value, message) in flags.items():
        cases[f"run-flag-{name}"] = Case(("run", str(FIELD_DEMO), flag, value), 1, message)
    return cases


def tree_cases(folder: Path) -> dict[str, Case]:
    """Libraries whose trees are exponential or too deep: refused at once, in bounded memory."""
    diamonds, chain = with_diamonds(30), with_chain(400)
    cases: dict[str, Case] = {}
    for name, text, message in (
        ("diamonds", diamonds, "nodes (limit 10,000): 'd15' (a subtree of 491,508 nodes)"),
        ("deep_chain", chain, "is 804 levels deep (limit 300)"),
    ):
        library = folder / f"tree_{name}.yaml"
        library.write_text(text)
        mission = folder / f"tree_mission_{name}.yaml"
        mission.write_text(MISSION_TEXT.replace(REFERENCE_LIBRARY.as_posix(), str(library)))
        cases[f"synth-{name}"] = Case(("synth", str(library), "-g", "At goal point"), 1, message)
        cases[f"synth_mission-{name}"] = Case(
            ("synth", str(mission), "-o", str(folder / f"out_{name}")), 1, message
        )
        cases[f"validate-{name}"] = Case(("validate", "--no-map", str(library)), 1, message)
        cases[f"run-{name}"] = Case(("run", str(mission)), 1, message)
    return cases


def name_and_output_cases(folder: Path) -> dict[str, Case]:
    """Names that would escape a folder or that are no text, primitives no vehicle has, and
    outputs that would overwrite an input: refused before anything is written or flown."""
    cases: dict[str, Case] = {}
    escape = folder / "name_dotdot.yaml"
    escape.write_text(MISSION_TEXT.replace("name: uav1", "name: ..", 1))
    cases["synth_mission-agent_named_dotdot"] = Case(
        ("synth", str(escape), "-o", str(folder / "out_dotdot")), 1, "agents[0].name: '..' is not"
    )
    surrogate = folder / "name_surrogate.yaml"
    surrogate.write_text(MISSION_TEXT.replace("name: field_demo", 'name: "\\udc80"', 1))
    cases["run-surrogate_name_with_plot"] = Case(
        ("run", str(surrogate), "--plot", str(folder / "surrogate.png")), 1, "not text: '\\udc80'"
    )
    library = folder / "unbound_library.yaml"
    library.write_text(
        REFERENCE_LIBRARY.read_text().replace(
            "  - name: Arm\n", "  - name: Arm\n    primitive: fly\n"
        )
    )
    unbound = folder / "unbound_mission.yaml"
    unbound.write_text(MISSION_TEXT.replace(REFERENCE_LIBRARY.as_posix(), str(library)))
    message = "actions[1].primitive: action 'Arm' runs the primitive 'fly', which neither"
    for command in ("plan", "run"):
        cases[f"{command}-unbound_primitive"] = Case((command, str(unbound)), 1, message)
    pickled = folder / "pickled.npz"  # what held: an .npz is never unpickled
    np.savez(pickled, free=np.array([{"a": 1}], dtype=object), origin=np.zeros(3), resolution=0.5)
    cases["map_info-npz_with_a_pickle"] = Case(
        ("map", "info", str(pickled)), 1, "'free' holds object values, not numbers"
    )
    mission = folder / "overwritten.yaml"
    mission.write_text(MISSION_TEXT)
    for flag in ("--report", "--plot"):
        cases[f"run-{flag[2:]}_over_the_mission"] = Case(
            ("run", str(mission), flag, str(mission)), 1, "refusing to overwrite an input"
        )
    cases["run-report_over_the_library"] = Case(
        ("run", str(mission), "--report", REFERENCE_LIBRARY.as_posix()), 1, "is the library of"
    )
    cases["run-report_and_plot_the_same_file"] = Case(
        ("run", str(mission), "--report", "p.png", "--plot", "p.png"), 1, "is also --report"
    )
    return cases
