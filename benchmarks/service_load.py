"""Load on ``missionctl serve``: 50 clients polling GET /api/agents at 2 Hz, 5 SSE subscribers,
and tasks added at 20 per second up to 1,000, on a served mission of 20 agents.

Goals (issue 13): p99 API latency <= 50 ms, no event missing from any stream, and the mission
loop keeping its rate (mission seconds per wall second at --time-scale 1).

The server is a real ``missionctl serve`` process (journaled, uvicorn on loopback); this process
is the load. The reference, in the same run, is the same server polled by one client before the
load starts, so that the ratio holds on a loaded machine. Run::

    .venv/bin/python benchmarks/service_load.py [--tasks 1000] [--clients 50]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
FIELD_DEMO = ROOT / "examples" / "field_demo" / "mission.yaml"


def mission_of_20(folder: Path) -> Path:
    """The field demo with 20 agents, two rows of ten along the main drift."""
    doc = yaml.safe_load(FIELD_DEMO.read_text())
    library = str((FIELD_DEMO.parent / doc["agents"][0]["library"]).resolve())
    doc["agents"] = [
        {
            "name": f"a{i:02d}",
            "library": library,
            "start_m": [2.0 + 2.0 * (i % 10), 29.0 if i < 10 else 31.0, 1.0],
            "speed_mps": 1.0,
        }
        for i in range(20)
    ]
    for task in doc["tasks"]:
        task.pop("requires", None)
    path = folder / "mission20.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def task_points(mission: Path, n: int, seed: int) -> list[list[float]]:
    """``n`` free points at inspection height (1.5-2.5 m), drawn with a fixed seed."""
    from missionctl.maps.occupancy import points_blocked
    from missionctl.mission import load_mission_map
    from missionctl.spec import load_mission

    grid = load_mission_map(load_mission(mission))
    free = np.argwhere(grid.state == 0)
    centres = grid.index_to_world(free)
    level = centres[(centres[:, 2] >= 1.5) & (centres[:, 2] <= 2.5)]
    rng = np.random.default_rng(seed)
    picked = level[rng.choice(len(level), size=n, replace=False)]
    assert not points_blocked(grid, picked).any()
    return [[round(float(c), 3) for c in p] for p in picked]


def start_server(mission: Path, journal: Path, log: Path) -> tuple[subprocess.Popen[str], str]:
    """``missionctl serve`` at --time-scale 1, its stderr to ``log`` (a pipe left unread would
    fill and stall it)."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "missionctl",
            "serve",
            str(mission),
            "--journal",
            str(journal),
            "--time-scale",
            "1",
            "--port",
            "0",
        ],
        cwd=ROOT,
        stderr=log.open("w"),
        stdout=subprocess.DEVNULL,
        text=True,
    )
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        m = re.search(r"serving on (http://\S+)", log.read_text())
        if m:
            return proc, m.group(1)
        time.sleep(0.1)
    raise SystemExit(f"serve did not start:\n{log.read_text()}")


def note(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def pct(values: list[float], q: float) -> float:
    """A percentile [ms]; a request that failed or timed out (30 s) counts as infinitely slow."""
    return float(np.percentile(np.asarray(values) * 1000.0, q)) if values else float("nan")


def failed(values: list[float]) -> int:
    return int(np.isinf(values).sum())


async def poller(
    client: httpx.AsyncClient, stop: asyncio.Event, out: list[float], phase_s: float
) -> None:
    await asyncio.sleep(phase_s)  # staggered over the first half second
    next_t = time.monotonic()
    while not stop.is_set():
        t0 = time.monotonic()
        try:
            r = await client.get("/api/agents")
            ok = r.status_code == 200
        except httpx.HTTPError:
            ok = False
        out.append(time.monotonic() - t0 if ok else math.inf)
        next_t += 0.5
        await asyncio.sleep(max(0.0, next_t - time.monotonic()))


async def subscriber(url: str, stop: asyncio.Event, seqs: list[int]) -> None:
    async with (
        httpx.AsyncClient(base_url=url, timeout=None) as client,
        client.stream("GET", "/api/events/stream") as r,
    ):
        async for line in r.aiter_lines():
            if line.startswith("id: "):
                seqs.append(int(line[4:]))
            if stop.is_set():
                return


async def adder(
    client: httpx.AsyncClient, points: list[list[float]], rate_hz: float, out: list[float]
) -> None:
    """Post the tasks at ``rate_hz`` whatever the answers take (an open-loop load)."""

    async def post(i: int, p: list[float]) -> None:
        t0 = time.monotonic()
        body = {"id": f"B{i:04d}", "location_m": p, "dwell_s": 2}
        try:
            r = await client.post("/api/tasks", json=body)
            ok = r.status_code == 201
        except httpx.HTTPError:
            ok = False
        out.append(time.monotonic() - t0 if ok else math.inf)

    start = time.monotonic()
    posts = []
    for i, p in enumerate(points):
        await asyncio.sleep(max(0.0, start + i / rate_hz - time.monotonic()))
        posts.append(asyncio.create_task(post(i, p)))
    await asyncio.gather(*posts)


async def mission_clock(client: httpx.AsyncClient) -> tuple[float, float]:
    return time.monotonic(), float((await client.get("/api/mission")).json()["t_s"])


def cpu_s(pid: int) -> float:
    """CPU time [s] the process has used (user + system, all its threads), from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def measure(
    url: str, points: list[list[float]], clients: int, subscribers: int, pid: int
) -> dict[str, Any]:
    limits = httpx.Limits(max_connections=clients + 10, max_keepalive_connections=clients + 10)
    async with httpx.AsyncClient(base_url=url, timeout=30, limits=limits) as client:
        note("reference: one poller for 10 s")
        stop, ref = asyncio.Event(), []
        w0, c0 = await mission_clock(client), cpu_s(pid)
        task = asyncio.create_task(poller(client, stop, ref, 0.0))
        await asyncio.sleep(10)
        stop.set()
        await task
        w1, c1 = await mission_clock(client), cpu_s(pid)
        note(f"load: {clients} pollers, {subscribers} streams, {len(points)} tasks at 20/s")
        stop = asyncio.Event()
        polls: list[float] = []
        posts: list[float] = []
        streams: list[list[int]] = [[] for _ in range(subscribers)]
        subs = [asyncio.create_task(subscriber(url, stop, s)) for s in streams]
        pollers = [
            asyncio.create_task(poller(client, stop, polls, 0.5 * i / clients))
            for i in range(clients)
        ]
        l0, d0 = await mission_clock(client), cpu_s(pid)
        await adder(client, points, 20.0, posts)
        l1, d1 = await mission_clock(client), cpu_s(pid)
        last = int((await client.get("/api/mission")).json()["last_event"])
        note(f"added; {last} events; waiting for the streams")
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and min((s[-1] if s else 0) for s in streams) < last:
            await asyncio.sleep(0.1)
        stop.set()
        await asyncio.gather(*pollers)
        for s in subs:
            s.cancel()
        await asyncio.gather(*subs, return_exceptions=True)
        history: list[int] = []
        while True:
            page = (await client.get("/api/events", params={"since": len(history)})).json()
            if not page:
                break
            history += [e["seq"] for e in page]
    missing = [len(set(range(1, last + 1)) - set(s)) for s in streams]
    duplicated = [len(s) - len(set(s)) for s in streams]
    return {
        "reference_ms": {"p50": pct(ref, 50), "p99": pct(ref, 99), "n": len(ref)},
        "agents_ms": {
            "p50": pct(polls, 50),
            "p95": pct(polls, 95),
            "p99": pct(polls, 99),
            "max": pct(polls, 100),
            "n": len(polls),
            "failed": failed(polls),
        },
        "add_task_ms": {
            "p50": pct(posts, 50),
            "p95": pct(posts, 95),
            "p99": pct(posts, 99),
            "max": pct(posts, 100),
            "n": len(posts),
            "failed": failed(posts),
        },
        "add_rate_hz": len(posts) / (l1[0] - l0[0]),
        "events": last,
        "history_matches": history[:last] == list(range(1, last + 1)),
        "missing_per_stream": missing,
        "duplicated_per_stream": duplicated,
        "mission_rate_reference": (w1[1] - w0[1]) / (w1[0] - w0[0]),
        "mission_rate_load": (l1[1] - l0[1]) / (l1[0] - l0[0]),
        # The server's CPU seconds per wall second: what it needed, or what a loaded machine
        # gave it.
        "server_cpu_reference": (c1 - c0) / (w1[0] - w0[0]),
        "server_cpu_load": (d1 - d0) / (l1[0] - l0[0]),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", type=int, default=1000)
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--subscribers", type=int, default=5)
    parser.add_argument("--seed", type=int, default=13)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        mission = mission_of_20(folder)
        points = task_points(mission, args.tasks, args.seed)
        proc, url = start_server(mission, folder / "load.journal", folder / "serve.log")
        note(f"serving on {url}")
        try:
            result = asyncio.run(measure(url, points, args.clients, args.subscribers, proc.pid))
        finally:
            # Two signals: the fleet lands where it is and the server ends at once.
            proc.send_signal(signal.SIGINT)
            time.sleep(1.0)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
            try:
                proc.wait(60)
            except subprocess.TimeoutExpired:
                proc.kill()
    result["load_average"] = os.getloadavg()[0]
    print(json.dumps(result, indent=2, allow_nan=True))
    ok = (
        result["agents_ms"]["p99"] <= 50
        and result["add_task_ms"]["p99"] <= 50
        and not any(result["missing_per_stream"])
        and result["mission_rate_load"] >= 0.95
    )
    print("goals met" if ok else "goals NOT met", file=sys.stderr)


if __name__ == "__main__":
    main()
