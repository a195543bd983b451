"""The mission journal: a SQLite file (WAL mode) that a served mission can be rebuilt from.

What it holds, per table:

``meta``
    One JSON value per key: the format and its version, the mission file's path and the
    SHA-256 of every input file (``inputs``), the options ``serve`` was started with, and the
    report written at a clean stop (``report``).
``commands``
    Every operator command the API acknowledged, in order, with the mission time it was applied.
``events``
    Every mission event, with its sequence number (the same as ``GET /api/events`` and the SSE
    ``id:``).
``tasks``
    The live task pool, one row per task: its definition and its status, holder and times.
``agents``
    Per agent, the state a resume needs (position, airborne, home, failed) and the figures the
    report sums (distance flown, distance to its last task).
``progress``
    One row: the mission clock, the rounds held and the bytes exchanged.

Durability: a :meth:`Journal.write` is one transaction, committed with ``synchronous=FULL``, so
what it returned for survives a SIGKILL of the process and a power cut. The API answers an
operator command only after the transaction that records the command and its events returned.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from missionctl.errors import JournalError
from missionctl.files import require_input
from missionctl.spec.model import Mission

__all__ = ["FORMAT", "VERSION", "Journal", "JournalBatch", "input_hashes"]

FORMAT = "missionctl-journal"
VERSION = 1

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE commands (
    seq INTEGER PRIMARY KEY, t_s REAL NOT NULL, kind TEXT NOT NULL, body TEXT NOT NULL
);
CREATE TABLE events (
    seq INTEGER PRIMARY KEY, t_s REAL NOT NULL, type TEXT NOT NULL,
    agent TEXT, task TEXT, data TEXT NOT NULL
);
CREATE TABLE tasks (
    id TEXT PRIMARY KEY, ord INTEGER NOT NULL, spec TEXT NOT NULL, added_s REAL NOT NULL,
    status TEXT NOT NULL, agent TEXT, assigned_s REAL, finished_s REAL
);
CREATE TABLE agents (name TEXT PRIMARY KEY, state TEXT NOT NULL);
CREATE TABLE progress (id INTEGER PRIMARY KEY CHECK (id = 1), state TEXT NOT NULL);
"""


def _dumps(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"), sort_keys=True, allow_nan=False)


def input_hashes(mission: Mission) -> dict[str, str]:
    """SHA-256 of the mission file and of every file it reads (libraries, a map file).

    Keys are the paths relative to the mission's folder, so that a journal can be resumed from
    another working directory or a moved checkout.
    """
    if mission.source is None:
        raise JournalError("a journaled mission must come from a file (mission.source is unset)")
    base = mission.source.resolve().parent
    files = [mission.source]
    files += [a.library.source for a in mission.agents if a.library.source is not None]
    if mission.map.file is not None:
        files.append(
            mission.map.file if mission.map.file.is_absolute() else base / mission.map.file
        )
    out: dict[str, str] = {}
    for f in files:
        path = f.resolve()
        key = os.path.relpath(path, base)
        if key not in out:
            out[key] = hashlib.sha256(path.read_bytes()).hexdigest()
    return out


@dataclass
class JournalBatch:
    """What one transaction writes: commands and events appended, tasks and agents upserted.

    ``events`` are ``(seq, event json)`` pairs with the JSON of
    :meth:`missionctl.mission.events.Event.to_json` (its ``t_s`` unrounded is taken separately).
    """

    commands: list[tuple[float, str, dict[str, Any]]] = field(default_factory=list)
    events: list[tuple[int, float, dict[str, Any]]] = field(default_factory=list)
    tasks: list[dict[str, Any]] = field(default_factory=list)
    agents: dict[str, dict[str, Any]] = field(default_factory=dict)
    progress: dict[str, Any] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(
            self.commands
            or self.events
            or self.tasks
            or self.agents
            or self.progress is not None
            or self.meta
        )


class Journal:
    """An open journal file. Use :meth:`create` for a new mission and :meth:`open` to read one.

    The connection may be used from several threads, one at a time (the served mission holds its
    lock around every call).
    """

    def __init__(self, path: Path, conn: sqlite3.Connection) -> None:
        self.path = path
        self._conn = conn
        self._closed = False

    # -- opening ----------------------------------------------------------------------------
    @classmethod
    def create(cls, path: Path, meta: Mapping[str, Any]) -> Journal:
        """A new journal at ``path`` (which must not exist) holding ``meta``."""
        if path.exists():
            raise JournalError(
                f"{path}: a journal already exists here; resume it with "
                f"'missionctl serve --resume {path}', or choose another file"
            )
        conn = cls._connect(path)
        try:
            with conn:
                conn.executescript(_SCHEMA)
                rows = {"format": FORMAT, "version": VERSION, **meta}
                conn.executemany(
                    "INSERT INTO meta (key, value) VALUES (?, ?)",
                    [(k, _dumps(v)) for k, v in rows.items()],
                )
        except sqlite3.Error as exc:
            conn.close()
            raise JournalError(f"{path}: cannot create the journal: {exc}") from None
        return cls(path, conn)

    @classmethod
    def open(cls, path: Path) -> Journal:
        """An existing journal, checked to be one (format and version)."""
        require_input(path, error=JournalError, missing="no such journal file")  # a pipe blocks
        with path.open("rb") as f:
            # Checked before SQLite opens it: opening in WAL mode would write beside the file.
            if f.read(16) != b"SQLite format 3\x00":
                raise JournalError(f"{path}: not a missionctl journal (not a SQLite database)")
        conn = cls._connect(path)
        try:
            row = conn.execute("SELECT value FROM meta WHERE key = 'format'").fetchone()
            version = conn.execute("SELECT value FROM meta WHERE key = 'version'").fetchone()
        except sqlite3.DatabaseError:
            conn.close()
            raise JournalError(
                f"{path}: not a missionctl journal (not a SQLite database with a meta table)"
            ) from None
        if row is None or json.loads(row[0]) != FORMAT:
            conn.close()
            raise JournalError(f"{path}: not a missionctl journal")
        if version is None or json.loads(version[0]) != VERSION:
            conn.close()
            got = None if version is None else json.loads(version[0])
            raise JournalError(
                f"{path}: journal version {got} is not supported (this missionctl writes {VERSION})"
            )
        return cls(path, conn)

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        try:
            conn = sqlite3.connect(path, check_same_thread=False, isolation_level="DEFERRED")
            conn.execute("PRAGMA journal_mode=WAL")
            # FULL in WAL mode syncs the log at every commit: an acknowledged command survives a
            # power cut, not only a crash of the process.
            conn.execute("PRAGMA synchronous=FULL")
        except sqlite3.Error as exc:
            raise JournalError(f"{path}: cannot open the journal: {exc}") from None
        return conn

    def close(self) -> None:
        """Checkpoint the WAL into the main file and close (a clean stop leaves one file)."""
        if self._closed:
            return
        self._closed = True
        try:
            self._conn.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            self._conn.close()

    # -- writing ----------------------------------------------------------------------------
    def write(self, batch: JournalBatch) -> None:
        """Commit ``batch`` in one transaction; when this returns, it is on disk."""
        if not batch:
            return
        c = self._conn
        try:
            with c:
                c.executemany(
                    "INSERT INTO commands (t_s, kind, body) VALUES (?, ?, ?)",
                    [(t, kind, _dumps(body)) for t, kind, body in batch.commands],
                )
                c.executemany(
                    "INSERT INTO events (seq, t_s, type, agent, task, data) VALUES (?,?,?,?,?,?)",
                    [
                        (
                            seq,
                            t_s,
                            e["type"],
                            e.get("agent"),
                            e.get("task"),
                            _dumps(e.get("data")),
                        )
                        for seq, t_s, e in batch.events
                    ],
                )
                c.executemany(
                    "INSERT INTO tasks (id, ord, spec, added_s, status, agent, assigned_s, "
                    "finished_s) VALUES (:id, (SELECT COUNT(*) FROM tasks), :spec, :added_s, "
                    ":status, :agent, :assigned_s, :finished_s) ON CONFLICT(id) DO UPDATE SET "
                    "spec = excluded.spec, status = excluded.status, agent = excluded.agent, "
                    "assigned_s = excluded.assigned_s, finished_s = excluded.finished_s",
                    [{**t, "spec": _dumps(t["spec"])} for t in batch.tasks],
                )
                c.executemany(
                    # An upsert keeps the row (and so the fleet's order, by rowid).
                    "INSERT INTO agents (name, state) VALUES (?, ?) "
                    "ON CONFLICT(name) DO UPDATE SET state = excluded.state",
                    [(n, _dumps(s)) for n, s in batch.agents.items()],
                )
                if batch.progress is not None:
                    c.execute(
                        "INSERT OR REPLACE INTO progress (id, state) VALUES (1, ?)",
                        (_dumps(batch.progress),),
                    )
                c.executemany(
                    "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                    [(k, _dumps(v)) for k, v in batch.meta.items()],
                )
        except sqlite3.Error as exc:
            raise JournalError(f"{self.path}: cannot write the journal: {exc}") from None

    # -- reading ----------------------------------------------------------------------------
    def meta(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self._conn.execute("SELECT key, value FROM meta")}

    def events(self, since: int = 0) -> list[tuple[int, float, dict[str, Any]]]:
        """Events after sequence number ``since``: ``(seq, t_s, event json)``, in order."""
        rows = self._conn.execute(
            "SELECT seq, t_s, type, agent, task, data FROM events WHERE seq > ? ORDER BY seq",
            (since,),
        )
        out = []
        for seq, t_s, type_, agent, task, data in rows:
            event: dict[str, Any] = {"t_s": round(t_s, 3), "type": type_}
            if agent is not None:
                event["agent"] = agent
            if task is not None:
                event["task"] = task
            parsed = json.loads(data)
            if parsed:
                event["data"] = parsed
            out.append((int(seq), float(t_s), event))
        return out

    def commands(self) -> list[tuple[int, float, str, dict[str, Any]]]:
        rows = self._conn.execute("SELECT seq, t_s, kind, body FROM commands ORDER BY seq")
        return [(int(s), float(t), k, json.loads(b)) for s, t, k, b in rows]

    def tasks(self) -> list[dict[str, Any]]:
        """Every task row in the order tasks were added."""
        rows = self._conn.execute(
            "SELECT id, spec, added_s, status, agent, assigned_s, finished_s FROM tasks "
            "ORDER BY ord"
        )
        keys = ("id", "spec", "added_s", "status", "agent", "assigned_s", "finished_s")
        out = []
        for row in rows:
            task = dict(zip(keys, row, strict=True))
            task["spec"] = json.loads(task["spec"])
            out.append(task)
        return out

    def agents(self) -> dict[str, dict[str, Any]]:
        rows = self._conn.execute("SELECT name, state FROM agents ORDER BY rowid")
        return {name: json.loads(state) for name, state in rows}

    def progress(self) -> dict[str, Any] | None:
        row = self._conn.execute("SELECT state FROM progress WHERE id = 1").fetchone()
        return None if row is None else json.loads(row[0])

    def last_seq(self) -> int:
        row = self._conn.execute("SELECT MAX(seq) FROM events").fetchone()
        return int(row[0] or 0)

    def check_inputs(self, current: Mapping[str, str]) -> None:
        """Refuse to resume when the mission or a file it reads is not the one journaled."""
        journaled: dict[str, str] = self.meta().get("inputs", {})
        for name, digest in journaled.items():
            now = current.get(name)
            if now is None:
                raise JournalError(
                    f"{self.path}: the journaled mission reads '{name}', this one does not"
                )
            if now != digest:
                raise JournalError(
                    f"{self.path}: '{name}' has changed since the journal was written "
                    f"(sha256 {digest[:12]}... journaled, {now[:12]}... now); a journal resumes "
                    "only the mission it recorded"
                )
        extra = sorted(set(current) - set(journaled))
        if extra:
            raise JournalError(
                f"{self.path}: this mission reads '{extra[0]}', which the journaled one did not"
            )
