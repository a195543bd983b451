"""Fleets of real processes for the tests: a coordinator and agent processes, each one a
``missionctl`` process, as on separate machines.

:class:`Fleet` starts them (optionally inside a network namespace, ``ip netns exec``), keeps
every one it started, and kills whatever is still running when it is closed, whether the test
passed or failed: tests hold a fleet in a fixture whose finalizer closes it.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import httpx
import yaml

from tests.conftest import FIELD_DEMO, ROOT

#: The mission key of the test fleets (64 hex digits: 32 bytes).
KEY = "5f1e" * 16
KEY_ENV = "MISSIONCTL_MISSION_KEY"


def free_port() -> int:
    """A TCP port free on loopback now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def fleet_mission(
    folder: Path,
    *,
    zenoh: dict[str, Any],
    auction: dict[str, Any] | None = None,
    name: str = "mission.yaml",
) -> Path:
    """The field demo as a mission file in ``folder``, with ``comms.zenoh`` for this test (and
    ``auction`` fields changed, if given)."""
    data = yaml.safe_load(FIELD_DEMO.read_text())
    for agent in data["agents"]:
        agent["library"] = str((FIELD_DEMO.parent / agent["library"]).resolve())
    data["comms"] = {"zenoh": zenoh}
    if auction:
        data["auction"] = {**data["auction"], **auction}
    path = folder / name
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


class Proc:
    """One ``missionctl ARGS`` process; its stderr goes to ``log`` and is read as it comes."""

    def __init__(
        self, args: Sequence[str], *, log: Path, prefix: Sequence[str] = (), env: dict[str, str]
    ) -> None:
        self.log = log
        self.lines: list[str] = []
        self.url: str | None = None
        self._served = threading.Event()
        self.proc = subprocess.Popen(
            [*prefix, sys.executable, "-m", "missionctl", *args],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, **env},
        )
        self._out: list[str] = []
        self._threads = [
            threading.Thread(target=self._read_err, daemon=True),
            threading.Thread(target=self._read_out, daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _read_err(self) -> None:
        assert self.proc.stderr is not None
        with self.log.open("w") as f:
            for line in self.proc.stderr:
                f.write(line)
                f.flush()
                self.lines.append(line.rstrip("\n"))
                m = re.match(r"serving on (http://\S+)", line)
                if m:
                    self.url = m.group(1)
                    self._served.set()
        self._served.set()

    def _read_out(self) -> None:
        assert self.proc.stdout is not None
        self._out.append(self.proc.stdout.read())

    @property
    def stderr(self) -> str:
        return "\n".join(self.lines)

    def wait_served(self, timeout_s: float = 60.0) -> str:
        if not self._served.wait(timeout_s) or self.url is None:
            raise AssertionError(f"serve did not start:\n{self.stderr}")
        return self.url

    def wait(self, timeout_s: float) -> int:
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            raise AssertionError(
                f"{self.log.stem} did not exit in {timeout_s} s:\n{self.stderr[-3000:]}"
            ) from None
        for t in self._threads:
            t.join(5)
        return self.proc.returncode

    def running(self) -> bool:
        return self.proc.poll() is None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(10)


class Fleet:
    """The processes one test started (see the module)."""

    def __init__(self, folder: Path, *, env: dict[str, str] | None = None) -> None:
        self.folder = folder
        self.env = {KEY_ENV: KEY, **(env or {})}
        self.procs: list[Proc] = []

    def start(self, label: str, *args: str, prefix: Sequence[str] = ()) -> Proc:
        proc = Proc(args, log=self.folder / f"{label}.log", prefix=prefix, env=self.env)
        self.procs.append(proc)
        return proc

    def serve(self, mission: Path, *args: str, prefix: Sequence[str] = ()) -> Proc:
        """``serve MISSION --transport zenoh`` on a free HTTP port (loopback of its namespace)."""
        return self.start(
            "serve",
            "serve",
            str(mission),
            "--transport",
            "zenoh",
            "--port",
            "0",
            *args,
            prefix=prefix,
        )

    def agent(
        self, mission: Path, name: str, *args: str, prefix: Sequence[str] = (), label: str = ""
    ) -> Proc:
        """``agent MISSION --name NAME``, its own report in ``<label>.json``."""
        label = label or name
        report = self.folder / f"{label}.json"
        return self.start(
            label,
            "agent",
            str(mission),
            "--name",
            name,
            "--report",
            str(report),
            *args,
            prefix=prefix,
        )

    def agent_report(self, label: str) -> dict[str, Any]:
        return dict(json.loads((self.folder / f"{label}.json").read_text()))

    def close(self) -> None:
        for proc in self.procs:
            proc.kill()


def get_json(url: str, path: str) -> Any:
    return httpx.get(url + path, timeout=10).json()
