"""A test bed of network namespaces: the coordinator in one, each agent in its own.

::

    coordinator ns           router ns                              agent ns i
    eth0 10.77.0.2 ──veth── c0 10.77.0.1    a<i> 10.77.<i>.1 ──veth── eth0 10.77.<i>.2
                                 └─ t<i> (TUN) ◀─▶ relay process ─┘

The router namespace forwards between the veth pairs, but policy routing sends every packet
between agent i and the coordinator, both ways, through the TUN device ``t<i>``, where the relay
(:mod:`tests.fleet.relay`) drops, delays or holds it before the kernel routes it on. Namespace
names are unique to the test process and the bed, so beds never collide, and :meth:`close`
deletes every namespace it made (with their interfaces), even after a failure.
"""

from __future__ import annotations

import itertools
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

from tests.conftest import ROOT

_beds = itertools.count()
_GET = "import sys, urllib.request; print(urllib.request.urlopen(sys.argv[1], timeout=10).read().decode())"
COORDINATOR_IP = "10.77.0.2"


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


def _sysctl(ns: str, key: str, value: str) -> None:
    path = "/proc/sys/" + key.replace(".", "/")
    subprocess.run(
        ["ip", "netns", "exec", ns, "sh", "-c", f"echo {value} > {path}"],
        check=True,
        capture_output=True,
    )


def sweep_stale() -> list[str]:
    """Delete the namespaces of test beds whose test process is gone (it was killed before its
    cleanup ran); the names carry the process id. The namespaces deleted."""
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    gone = []
    for line in listed.splitlines():
        name = line.split(" ", 1)[0]
        m = re.fullmatch(r"mcz(\d+)n\d+[cra]\d*", name)
        if m and not Path(f"/proc/{m.group(1)}").exists():
            subprocess.run(["ip", "netns", "del", name], capture_output=True)
            gone.append(name)
    return gone


class NamespaceBed:
    """Namespaces for a coordinator and ``agents`` agents, and the relay between them."""

    def __init__(self, agents: int, folder: Path) -> None:
        sweep_stale()
        self.tag = f"mcz{os.getpid()}n{next(_beds)}"
        self.coordinator = f"{self.tag}c"
        self.router = f"{self.tag}r"
        self.agents = [f"{self.tag}a{i}" for i in range(1, agents + 1)]
        self.tuns = [f"t{i}" for i in range(1, agents + 1)]
        self.made: list[str] = []
        self.relay: subprocess.Popen[str] | None = None
        self.folder = folder
        try:
            self._build()
        except BaseException:
            self.close()
            raise

    def exec_prefix(self, ns: str) -> list[str]:
        return ["ip", "netns", "exec", ns]

    def agent_ns(self, index: int) -> str:
        """The namespace of agent ``index`` (1-based)."""
        return self.agents[index - 1]

    def _ns(self, name: str) -> None:
        _ip("netns", "add", name)
        self.made.append(name)
        _ip("-n", name, "link", "set", "lo", "up")

    def _veth(self, ns_a: str, name_a: str, ns_b: str, name_b: str) -> None:
        left, right = f"{self.tag}x", f"{self.tag}y"
        _ip("link", "add", left, "type", "veth", "peer", "name", right)
        _ip("link", "set", left, "netns", ns_a)
        _ip("link", "set", right, "netns", ns_b)
        _ip("-n", ns_a, "link", "set", left, "name", name_a)
        _ip("-n", ns_b, "link", "set", right, "name", name_b)

    def _build(self) -> None:
        for ns in (self.coordinator, self.router, *self.agents):
            self._ns(ns)
        r = self.router
        for key in ("net.ipv4.ip_forward",):
            _sysctl(r, key, "1")
        for key in ("net.ipv4.conf.all.rp_filter", "net.ipv4.conf.default.rp_filter"):
            _sysctl(r, key, "0")
        self._veth(self.coordinator, "eth0", r, "c0")
        _ip("-n", self.coordinator, "addr", "add", f"{COORDINATOR_IP}/24", "dev", "eth0")
        _ip("-n", self.coordinator, "link", "set", "eth0", "up")
        _ip("-n", self.coordinator, "route", "add", "default", "via", "10.77.0.1")
        _ip("-n", r, "addr", "add", "10.77.0.1/24", "dev", "c0")
        _ip("-n", r, "link", "set", "c0", "up")
        for i, (ns, tun) in enumerate(zip(self.agents, self.tuns, strict=True), start=1):
            self._veth(ns, "eth0", r, f"a{i}")
            _ip("-n", ns, "addr", "add", f"10.77.{i}.2/24", "dev", "eth0")
            _ip("-n", ns, "link", "set", "eth0", "up")
            _ip("-n", ns, "route", "add", "default", "via", f"10.77.{i}.1")
            _ip("-n", r, "addr", "add", f"10.77.{i}.1/24", "dev", f"a{i}")
            _ip("-n", r, "link", "set", f"a{i}", "up")
            _ip("-n", r, "tuntap", "add", "dev", tun, "mode", "tun")
            _ip("-n", r, "link", "set", tun, "up")
            table = str(100 + i)
            _ip("-n", r, "route", "add", "default", "dev", tun, "table", table)
            _ip("-n", r, "rule", "add", "iif", f"a{i}", "lookup", table)
            _ip("-n", r, "rule", "add", "iif", "c0", "to", f"10.77.{i}.0/24", "lookup", table)
        self.relay = subprocess.Popen(
            [*self.exec_prefix(r), sys.executable, "-m", "tests.fleet.relay", *self.tuns],
            cwd=ROOT,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        assert self.relay.stdout is not None
        line = self.relay.stdout.readline().strip()
        if line != "ready":
            raise RuntimeError(f"the relay did not start: {line!r}")
        for i, tun in enumerate(self.tuns, start=1):
            # Packets the relay writes back come in on the TUN: accept them from there too.
            _sysctl(r, f"net.ipv4.conf.{tun}.rp_filter", "0")
            _sysctl(r, f"net.ipv4.conf.a{i}.rp_filter", "0")

    def get_json(self, ns: str, url: str) -> Any:
        """GET ``url`` from inside namespace ``ns`` (a server on that namespace's loopback)."""
        out = subprocess.run(
            [*self.exec_prefix(ns), sys.executable, "-c", _GET, url],
            capture_output=True,
            text=True,
            timeout=30,
        )
        return json.loads(out.stdout) if out.returncode == 0 else None

    def say(self, command: str) -> str | None:
        """Send the relay a command; the line it prints back, for ``stats``."""
        assert self.relay is not None and self.relay.stdin is not None
        self.relay.stdin.write(command + "\n")
        self.relay.stdin.flush()
        if command == "stats":
            assert self.relay.stdout is not None
            return self.relay.stdout.readline().strip()
        return None

    def close(self) -> None:
        if self.relay is not None and self.relay.poll() is None:
            self.relay.kill()
            self.relay.wait(10)
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True)
        self.made.clear()
