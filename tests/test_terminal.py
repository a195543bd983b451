"""Names and paths reach terminals and CI logs spelled out, never obeyed (missionctl/terminal.py)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from missionctl.terminal import github_data, github_property, printable
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY, CliRun
from tests.spec.helpers import MISSION, validate, write

TITLE_SET = "\x1b]0;pwned\x07"  # sets the terminal's title
CLEAR = "\x1b[2J"
RTL = "\u202e"


def test_printable_spells_out_control_characters() -> None:
    assert printable(f"a{CLEAR}b{RTL}c\rd\ne") == "a\\x1b[2Jb\\u202ec\\x0dd\ne"
    assert printable("one\ntwo", newlines=False) == "one\\x0atwo"
    assert printable("Zürich ∞ 日本") == "Zürich ∞ 日本"  # printable text stays as it is
    # A file name of bytes that are not UTF-8 reaches Python as lone surrogates.
    assert printable("m\udc80.yaml") == "m\\udc80.yaml"


def test_github_escapes_data_and_properties() -> None:
    assert github_data("50%\r\nnext") == "50%25%0D%0Anext"
    assert github_property("a:b,c%d\ne") == "a%3Ab%2Cc%25d%0Ae"


def test_a_path_with_control_codes_is_spelled_out(tmp_path: Path) -> None:
    path = write(
        tmp_path, f"m{TITLE_SET}{CLEAR}.yaml", MISSION.replace("speed_mps: 1", "speed_mps: 0")
    )
    code, out = validate(path)
    assert code == 1
    assert "\x1b" not in out and "\x07" not in out
    assert out == (
        f"{tmp_path}/m\\x1b]0;pwned\\x07\\x1b[2J.yaml:9:16: agents[0].speed_mps: must be greater "
        "than 0, got 0\n"
    )


def test_a_file_name_that_is_not_utf8_is_spelled_out(tmp_path: Path) -> None:
    raw = os.path.join(os.fsencode(tmp_path), b"m\x80.yaml")
    with open(raw, "w") as handle:
        handle.write(MISSION.replace("speed_mps: 1", "speed_mps: 0"))
    code, out = validate(os.fsdecode(raw))
    assert code == 1
    assert (
        out
        == f"{tmp_path}/m\\udc80.yaml:9:16: agents[0].speed_mps: must be greater than 0, got 0\n"
    )
    out.encode("utf-8")  # strict: it can be written to any UTF-8 terminal or log


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (MISSION.replace("name: m\n", 'name: "\\udc80"\n'), "2:7: not text: '\\udc80'"),
        (MISSION + '"\\ud800x": 1\n', "13:1: not text: '\\ud800'"),
    ],
)
def test_a_lone_surrogate_in_a_document_is_refused(tmp_path: Path, text: str, problem: str) -> None:
    """``name: "\\udc80"`` validated, then ``run --plot`` died in matplotlib after the report."""
    path = write(tmp_path, "m.yaml", text)
    assert validate(path) == (
        1,
        f"{path}:{problem} is half of a UTF-16 surrogate pair, not a character\n",
    )


def test_a_crafted_file_name_cannot_inject_a_github_annotation(tmp_path: Path) -> None:
    # Without escaping, the name closes the annotation and starts a ::warning of its own.
    name = "x,line=1::fake%0A::warning file=y.yaml\n::warning::pwned.yaml"
    path = write(tmp_path, name, MISSION.replace("speed_mps: 1", "speed_mps: 0"))
    code, out = validate(path, fmt="github")
    assert code == 1
    (line,) = out.splitlines()
    shown = str(path).replace("%", "%25").replace("\n", "%0A").replace(":", "%3A")
    assert line == (
        f"::error file={shown.replace(',', '%2C')},line=9,col=16::agents[0].speed_mps: must be "
        "greater than 0, got 0"
    )


def test_a_mission_name_is_text_in_plan_tables(cli: CliRun, tmp_path: Path) -> None:
    # ANSI, an RTL override and rich markup ('[/]' raised MarkupError, '[blink]' blinked).
    name = f"{CLEAR}field {RTL}demo [/] [blink]x"
    text = FIELD_DEMO.read_text().replace("name: field_demo", json.dumps({"name": name})[1:-1])
    text = text.replace(
        "../../capability_libraries/px4_quadrotor.yaml", REFERENCE_LIBRARY.as_posix()
    )
    mission = write(tmp_path, "m.yaml", text)
    code, out, err = cli("plan", str(mission))
    assert code == 0, err
    assert "\x1b" not in out and RTL not in out
    assert "\\x1b[2Jfield \\u202edemo [/] [blink]x: bids" in out


def test_an_error_naming_a_condition_is_spelled_out(cli: CliRun) -> None:
    code, _, err = cli("synth", str(REFERENCE_LIBRARY), "--goal", f"At {CLEAR}home")
    assert code == 1
    assert err == (
        f"error: {REFERENCE_LIBRARY}: goal 'At \\x1b[2Jhome' is not achieved by any action "
        "(did you mean 'At home'?)\n"
    )


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (
            MISSION.replace("name: a\n", "name: ..\n"),
            "6:11: agents[0].name: '..' is not a name of letters, digits, '_', '.' and '-' (not "
            "'.' or '..', which name folders)",
        ),
        (
            MISSION.replace("{id: T1,", "{id: .,"),
            "12:10: tasks[0].id: '.' is not a name of letters, digits, '_', '.' and '-' (not '.' "
            "or '..', which name folders)",
        ),
    ],
)
def test_names_that_would_escape_a_folder_are_refused(
    tmp_path: Path, text: str, problem: str
) -> None:
    path = write(tmp_path, "m.yaml", text)
    assert validate(path) == (1, f"{path}:{problem}\n")


@pytest.mark.parametrize("name", ["..", ".", "../up", "a\\\\b"])
def test_library_names_that_would_escape_a_folder_are_refused(tmp_path: Path, name: str) -> None:
    text = REFERENCE_LIBRARY.read_text().replace("name: px4_quadrotor", f'name: "{name}"')
    path = write(tmp_path, "lib.yaml", text)
    code, out = validate(path)
    assert code == 1
    assert out.endswith(
        ": name: '"
        + name.replace("\\\\", "\\")
        + "' is not a name without '/' or '\\' that is not '.' or '..'\n"
    )
