"""The SQLite journal: format checks, group commit, durability before the answer, hashes, resume
and the report rebuilt from the journal alone."""

from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.errors import JournalError
from missionctl.service.journal import Journal, JournalBatch, input_hashes
from missionctl.service.writer import merge
from tests.conftest import FIELD_DEMO
from tests.service.conftest import MakeServed, api_client, steps


def test_create_refuses_an_existing_file_and_open_refuses_other_files(tmp_path: Path) -> None:
    path = tmp_path / "j.db"
    Journal.create(path, {"mission": "m"}).close()
    with pytest.raises(JournalError) as info:
        Journal.create(path, {})
    assert str(info.value) == (
        f"{path}: a journal already exists here; resume it with 'missionctl serve --resume "
        f"{path}', or choose another file"
    )
    text = tmp_path / "notes.txt"
    text.write_text("hello\n" * 100)
    with pytest.raises(JournalError) as info:
        Journal.open(text)
    assert str(info.value) == f"{text}: not a missionctl journal (not a SQLite database)"
    other = tmp_path / "other.db"
    sqlite3.connect(other).execute("CREATE TABLE meta (key TEXT, value TEXT)").connection.commit()
    with pytest.raises(JournalError) as info:
        Journal.open(other)
    assert str(info.value) == f"{other}: not a missionctl journal"
    with pytest.raises(JournalError) as info:
        Journal.open(tmp_path / "missing.db")
    assert str(info.value) == f"{tmp_path / 'missing.db'}: no such journal file"


def test_the_journal_is_in_wal_mode_with_full_sync(tmp_path: Path) -> None:
    journal = Journal.create(tmp_path / "j.db", {})
    assert journal._conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert journal._conn.execute("PRAGMA synchronous").fetchone()[0] == 2  # FULL
    journal.close()


def _row(i: int, status: str) -> dict[str, Any]:
    spec = {"id": f"T{i}", "location_m": [float(i), 0.0, 1.0]}
    return {
        "id": f"T{i}",
        "spec": spec,
        "added_s": 0.0,
        "status": status,
        "agent": None,
        "assigned_s": None,
        "finished_s": None,
    }


batches = st.lists(
    st.builds(
        lambda tasks, agents, n_events, progress: (tasks, agents, n_events, progress),
        st.lists(st.tuples(st.integers(0, 4), st.sampled_from(["open", "queued", "finished"]))),
        st.dictionaries(st.sampled_from(["a", "b"]), st.integers(0, 9)),
        st.integers(0, 3),
        st.one_of(st.none(), st.integers(0, 100)),
    ),
    max_size=6,
)


def _contents(journal: Journal) -> tuple[Any, ...]:
    return (
        journal.tasks(),
        journal.agents(),
        journal.progress(),
        journal.events(),
        journal.commands(),
    )


@settings(max_examples=40, deadline=None)
@given(batches)
def test_a_merged_batch_writes_what_the_batches_write_one_by_one(
    tmp_path_factory: pytest.TempPathFactory, spec: list[Any]
) -> None:
    folder = tmp_path_factory.mktemp("merge")
    seq = 0
    made = []
    for tasks, agents, n_events, progress in spec:
        b = JournalBatch()
        b.tasks = [_row(i, status) for i, status in tasks]
        b.agents = {name: {"v": v} for name, v in agents.items()}
        for _ in range(n_events):
            seq += 1
            b.events.append((seq, float(seq), {"type": "e", "t_s": float(seq), "data": {"n": seq}}))
        b.commands.append((float(seq), "cmd", {"n": seq}))
        b.progress = None if progress is None else {"t_s": progress}
        made.append(b)
    one_by_one = Journal.create(folder / "a.db", {})
    for b in made:
        one_by_one.write(b)
    merged = Journal.create(folder / "b.db", {})
    merged.write(merge(made))
    assert _contents(one_by_one) == _contents(merged)
    one_by_one.close()
    merged.close()


def test_input_hashes_refuse_another_mission(tmp_path: Path) -> None:
    from missionctl.spec import load_mission

    folder = tmp_path / "examples" / "field_demo"
    shutil.copytree(FIELD_DEMO.parent, folder)
    shutil.copytree(
        FIELD_DEMO.parents[2] / "capability_libraries", tmp_path / "capability_libraries"
    )
    mission_file = folder / "mission.yaml"
    hashes = input_hashes(load_mission(mission_file))
    assert set(hashes) == {"mission.yaml", "../../capability_libraries/px4_quadrotor.yaml"}
    journal = Journal.create(tmp_path / "j.db", {"inputs": hashes})
    journal.check_inputs(hashes)
    mission_file.write_text(mission_file.read_text().replace("dwell_s: 10}", "dwell_s: 11}", 1))
    with pytest.raises(JournalError) as info:
        journal.check_inputs(input_hashes(load_mission(mission_file)))
    message = str(info.value)
    assert message.startswith(
        f"{tmp_path / 'j.db'}: 'mission.yaml' has changed since the journal was written (sha256 "
    )
    assert message.endswith("a journal resumes only the mission it recorded")
    journal.close()


def test_a_command_is_on_disk_when_the_api_answers(make_served: MakeServed, tmp_path: Path) -> None:
    path = tmp_path / "j.db"
    served = make_served(journal=Journal.create(path, {"mission": "field_demo"}))
    steps(served, 3)
    with api_client(served) as client:
        r = client.post("/api/tasks", json={"id": "T9", "location_m": [30.0, 30.0, 2.5]})
        assert r.status_code == 201
        # Another connection (as another process would) sees the command and the task, open:
        # a resume from here auctions it.
        other = sqlite3.connect(path)
        kinds = [k for (k,) in other.execute("SELECT kind FROM commands")]
        status = other.execute("SELECT status FROM tasks WHERE id = 'T9'").fetchone()
        assert kinds == ["add_task"]
        assert status == ("open",)
        # The pool takes it at the next step, which logs (and journals) its event.
        steps(served, 1)
        served._writer.submit(JournalBatch(), 0).wait(30)  # after the step's batch
        added = other.execute(
            "SELECT seq FROM events WHERE type = 'task_added' AND task = 'T9'"
        ).fetchall()
        other.close()
        assert len(added) == 1
        # The event feed shows only what is on disk, so its last seq is the journal's.
        last = client.get("/api/mission").json()["last_event"]
        assert last >= added[0][0]


def test_the_report_rebuilt_from_the_journal_equals_the_served_report(
    make_served: MakeServed, tmp_path: Path
) -> None:
    from missionctl.report.model import report_json
    from missionctl.service.server import report_from_journal

    path = tmp_path / "j.db"
    served = make_served(journal=Journal.create(path, {"mission": "field_demo"}))
    steps(served, 400)
    with api_client(served) as client:
        client.post("/api/tasks", json={"id": "T9", "location_m": [30.0, 30.0, 2.5], "dwell_s": 3})
        client.post("/api/agents/uav1/commands", json={"command": "exclude"})
        steps(served, 100)
        client.post("/api/agents/uav1/commands", json={"command": "resume"})
    steps(served, 5000)
    assert served.run.done
    final = served.close()
    rebuilt = report_from_journal(path)
    assert json_of(report_json(rebuilt)) == final
    finished = [e["task"] for e in final["events"] if e["type"] == "finished"]
    assert sorted(finished) == ["T1", "T2", "T3", "T4", "T5", "T6", "T7", "T9"]


def json_of(text: str) -> Any:
    import json

    return json.loads(text)
