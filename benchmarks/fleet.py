"""Agents on their own machines over Zenoh: bytes per second per agent, and the round latency
from announce to awards, on loopback and through the lossy relay between network namespaces.

Goal (issue 15): the few hundred bytes per second per agent of the reference system's mesh, in
the field demo. Each side is the field demo flown by ``serve --transport zenoh`` and three
``missionctl agent`` processes (the test fleets of ``tests/fleet``), at ``--time-scale``:

- ``loopback``: every process on 127.0.0.1;
- ``relay`` (root only): each agent in its own network namespace, every packet between it and
  the coordinator through the relay of ``tests/fleet/relay.py``, which loses 20 % of them and
  holds each for 200 ms, both ways.

The reference, in the same run, is the dry run of the same mission: every message it sends,
encoded, over the simulated mesh (no seal, no Zenoh, no TCP).

Figures:

- *payload*: the frames an agent sent and received (encoded message, 25-byte seal), per second
  of mission time;
- *link* (relay only): the IP packets that crossed the agent's link both ways (TCP/IP headers,
  Zenoh framing and keep-alives, TCP retransmissions and acknowledgements), per second of
  mission time and of wall time. Zenoh's keep-alives and TCP's timers run on wall time, so at a
  time scale of N they cost N times less per mission second than they would in the field: the
  wall figure is their upper bound at 1x;
- *round latency*: wall time from an announce to the last fresh award of its round, as a passive
  Zenoh peer next to the coordinator sees them go by (``benchmarks/fleet_observer.py``): the
  bids' round trip through the network and the coordinator's wait for them (at most
  ``comms.zenoh.reply_timeout_s``, 2 s here).

Run (the relay side needs root; ``--no-relay`` skips it)::

    .venv/bin/python benchmarks/fleet.py [--time-scale 5] [--no-relay]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.fleet.netns import COORDINATOR_IP, NamespaceBed  # noqa: E402
from tests.fleet.procs import Fleet, fleet_mission, free_port  # noqa: E402

AGENTS = ("uav1", "uav2", "uav3")
PREFIX = "missionctl/field_demo"
#: The network settings of the namespace test (tests/fleet/test_netns.py), on both sides.
HEARTBEAT_TIMEOUT_S, REPLY_TIMEOUT_S = 15.0, 2.0
LOSS, DELAY_S = 0.2, 0.2


def _observer(locator: str, prefix: list[str]) -> subprocess.Popen[str]:
    script = str(ROOT / "benchmarks" / "fleet_observer.py")
    proc = subprocess.Popen(
        [*prefix, sys.executable, script, locator, "--prefix", PREFIX],
        cwd=ROOT,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout is not None
    if proc.stdout.readline().strip() != "ready":
        raise RuntimeError("the observer did not start")
    return proc


#: The awards of one round leave in one step of the coordinator, within this much [s].
_BURST_S = 0.05
#: A round closes a coordinator step after its announce at the earliest; the awards of the round
#: before leave in the same step as the announce, within this much of it [s].
_SAME_STEP_S = 0.005


def round_latencies_s(seen: list[list[Any]]) -> list[float]:
    """Per round that gave awards: from its announce to the last of its awards.

    The awards of a round carry the same round number and leave together (the first sending of
    each: an award sent again until acknowledged is left out); its announce is the last one seen
    before them, not counting one that went out in the same step as they did (the next round's,
    announced as the round before closed).
    """
    announces = sorted(item[0] for item in seen if item[1] == "announce")
    first: dict[tuple[str, int], float] = {}
    rounds: dict[int, list[float]] = {}
    for item in sorted(seen, key=lambda x: x[0]):
        if item[1] == "award" and (item[2], item[3]) not in first:
            first[(item[2], item[3])] = item[0]
            rounds.setdefault(item[4], []).append(item[0])
    out = []
    for times in rounds.values():
        burst = [t for t in times if t - times[0] <= _BURST_S]
        before = [a for a in announces if a < burst[0] - _SAME_STEP_S]
        if before:
            out.append(burst[-1] - before[-1])
    return out


def fly(side: str, folder: Path, time_scale: float) -> dict[str, Any]:
    """Fly the field demo on one side; its figures."""
    relay = side == "relay"
    locator = f"tcp/{COORDINATOR_IP}:7447" if relay else f"tcp/127.0.0.1:{free_port()}"
    mission = fleet_mission(
        folder,
        zenoh={
            "coordinator": {"listen": [locator]},
            "agents": {"connect": [locator]},
            "reply_timeout_s": REPLY_TIMEOUT_S,
        },
        auction={"heartbeat_timeout_s": HEARTBEAT_TIMEOUT_S},
    )
    bed = NamespaceBed(len(AGENTS), folder) if relay else None
    fleet = Fleet(folder)
    observer = None
    try:
        if bed is not None:
            bed.say(f"loss {LOSS}")
            bed.say(f"delay {DELAY_S}")
        report = folder / "report.json"
        in_c = bed.exec_prefix(bed.coordinator) if bed else []
        serve = fleet.serve(
            mission,
            *("--time-scale", str(time_scale), "--exit-when-done", "--report", str(report)),
            prefix=in_c,
        )
        observer = _observer(locator, in_c)
        for i, name in enumerate(AGENTS, start=1):
            fleet.agent(mission, name, prefix=bed.exec_prefix(bed.agent_ns(i)) if bed else [])
        t0 = time.monotonic()
        if serve.wait(900) != 0:
            raise RuntimeError(f"serve failed:\n{serve.stderr[-2000:]}")
        wall_s = time.monotonic() - t0
        for proc in fleet.procs[1:]:
            proc.wait(120)
        assert observer.stdin is not None and observer.stdout is not None
        observer.stdin.write("quit\n")
        observer.stdin.flush()
        seen = json.loads(observer.stdout.readline())
        stats = json.loads(bed.say("stats") or "{}") if bed else {}
    finally:
        if observer is not None and observer.poll() is None:
            observer.kill()
        fleet.close()
        if bed is not None:
            bed.close()
    doc = json.loads(report.read_text())
    duration = float(doc["duration_s"])
    payload = {}
    for name in AGENTS:
        agent = fleet.agent_report(name)
        own = sum(agent["bytes_out"].values()) + sum(agent["bytes_in"].values())
        payload[name] = own / duration
    link: dict[str, float] = {}
    for i, name in enumerate(AGENTS, start=1):
        if stats:
            link[name] = sum(stats.get(f"t{i} {way} bytes", 0) for way in ("up", "down"))
    rounds = round_latencies_s(seen)
    return {
        "side": side,
        "duration_s": duration,
        "wall_s": wall_s,
        "finished": sum(1 for t in doc["tasks"] if t["status"] == "finished"),
        "payload_Bps": payload,
        "link_Bps_mission": {k: v / duration for k, v in link.items()},
        "link_Bps_wall": {k: v / wall_s for k, v in link.items()},
        "rounds": len(rounds),
        "latency_ms": sorted(1000 * r for r in rounds),
        "seen": seen,
        "events": [
            [e["t_s"], e["type"], e.get("agent"), e.get("task")]
            for e in doc["events"]
            if e["type"] in ("announced", "bid", "awarded", "agent_lost", "agent_recovered")
        ],
    }


def dry_reference() -> dict[str, Any]:
    from missionctl.dry_run import run_mission
    from missionctl.spec import load_mission

    report = run_mission(load_mission(ROOT / "examples" / "field_demo" / "mission.yaml"))
    return {
        "duration_s": report.duration_s,
        "per_agent_Bps": report.bytes_exchanged / report.duration_s / len(AGENTS),
    }


def _q(values: list[float], q: float) -> float:
    return values[min(len(values) - 1, int(q * len(values)))] if values else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--time-scale", type=float, default=5.0)
    parser.add_argument("--no-relay", action="store_true", help="Skip the namespace side.")
    parser.add_argument(
        "--raw", metavar="FILE", type=Path, help="Write what the observer saw, and the events."
    )
    args = parser.parse_args()
    load0 = os.getloadavg()
    ref = dry_reference()
    sides = ["loopback"] + ([] if args.no_relay or os.geteuid() != 0 else ["relay"])
    results = []
    for side in sides:
        with tempfile.TemporaryDirectory(prefix=f"fleet-{side}-") as tmp:
            results.append(fly(side, Path(tmp), args.time_scale))
    load1 = os.getloadavg()
    print(f"load average {load0[0]:.1f} at the start, {load1[0]:.1f} at the end")
    print(
        f"reference (dry run, encoded messages only): {ref['per_agent_Bps']:.0f} B/s per agent, "
        f"mission {ref['duration_s']:.0f} s"
    )
    for r in results:
        pay = ", ".join(f"{k} {v:.0f}" for k, v in r["payload_Bps"].items())
        lat = r["latency_ms"]
        print(
            f"{r['side']}: mission {r['duration_s']:.0f} s in {r['wall_s']:.0f} s wall, "
            f"{r['finished']} tasks finished; payload B/s per agent: {pay}"
        )
        if r["link_Bps_mission"]:
            per_m = ", ".join(f"{k} {v:.0f}" for k, v in r["link_Bps_mission"].items())
            per_w = ", ".join(f"{k} {v:.0f}" for k, v in r["link_Bps_wall"].items())
            print(f"  link B/s per agent, per mission s: {per_m}; per wall s: {per_w}")
        print(
            f"  round latency over {r['rounds']} rounds: median {statistics.median(lat):.0f} ms, "
            f"p90 {_q(lat, 0.9):.0f} ms, max {max(lat):.0f} ms"
            if lat
            else "  no rounds seen"
        )
    if args.raw is not None:
        args.raw.write_text(json.dumps(results))
    for r in results:
        del r["seen"], r["events"]
    print(json.dumps({"load": [load0, load1], "reference": ref, "sides": results}))


if __name__ == "__main__":
    main()
