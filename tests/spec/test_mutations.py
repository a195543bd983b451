"""Mutated valid documents never produce a traceback: exit code 0 or 1, one line per problem."""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY
from tests.spec.helpers import validate

_MISSION = yaml.safe_load(FIELD_DEMO.read_text())
for _agent in _MISSION["agents"]:
    _agent["library"] = REFERENCE_LIBRARY.as_posix()
_LIBRARY = yaml.safe_load(REFERENCE_LIBRARY.read_text())
BASES = [_MISSION, _LIBRARY]

JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**6), max_value=10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.integers(), max_size=4),
    st.dictionaries(st.text(max_size=6), st.integers(), max_size=3),
)


def _containers(node: Any, out: list[Any]) -> list[Any]:
    if isinstance(node, dict | list):
        out.append(node)
        for child in node.values() if isinstance(node, dict) else node:
            _containers(child, out)
    return out


@st.composite
def mutated(draw: st.DrawFn) -> str:
    doc = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(min_value=1, max_value=4))):
        containers = _containers(doc, [])
        target = draw(st.sampled_from(containers))
        if not target:
            continue
        keys = list(target) if isinstance(target, dict) else list(range(len(target)))
        key = draw(st.sampled_from(keys))
        op = draw(st.sampled_from(["delete", "retype", "insert"]))
        if op == "delete":
            del target[key]
        elif op == "retype":
            target[key] = draw(JUNK)
        elif isinstance(target, dict):
            target[draw(st.text(min_size=1, max_size=8))] = draw(JUNK)
        else:
            target.insert(key, draw(JUNK))
    text = yaml.safe_dump(doc, sort_keys=False)
    if draw(st.booleans()):
        text = text[: draw(st.integers(min_value=0, max_value=len(text)))]
    if draw(st.booleans()):
        at = draw(st.integers(min_value=0, max_value=len(text)))
        text = text[:at] + draw(st.text(max_size=6)) + text[at:]
    return text


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutations_never_crash(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "doc.yaml"
        path.write_text(text, encoding="utf-8")
        code, out = validate(path, check_map=True)  # the map check must not crash either
    assert code in (0, 1)
    if code == 1:
        lines = out.splitlines()
        assert lines, "exit 1 must report at least one problem"
        for line in lines:
            assert line.startswith(f"{path}:"), line


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_never_crash(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "doc.yaml"
        path.write_bytes(data)
        code, out = validate(path)
    assert code == 1
    assert out.startswith(f"{path}:")
