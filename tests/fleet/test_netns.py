"""The field demo over a bad mesh: each agent in its own network namespace, every packet between
it and the coordinator through a relay that loses 20 % of them and delays each by 200 ms, both
ways; and one agent's link cut for 30 s of mission time while it flies to a task.

The mission must still finish every task exactly once, and no agent may act on an award, cancel
or command twice. The cut agent is lost, and its task follows the mission's reallocation policy
(``assume_done``: nobody else flies to it); the agent keeps flying to it, comes back into contact,
keeps it and reports it finished. Namespaces need root (CI runs as root); the test bed deletes
them, and the fleet kills its processes, whether the test passed or not.

The mission runs at five times real time, so that the test takes about a minute; the network
does not: 200 ms of delay and TCP's retransmission timers stay what they are, and are five times
longer in mission time (a harsher mesh than the figures say). The heartbeat timeout is 15 s of
mission time (3 s of wall time), as the loopback test's is 30 s at ten times, so that TCP's
retransmissions on this lossy link and a process stalled on a loaded machine are not taken for a
lost agent; the 30 s cut is twice that.
"""

from __future__ import annotations

import json
import re
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest

from tests.fleet.netns import COORDINATOR_IP, NamespaceBed
from tests.fleet.procs import Fleet, fleet_mission
from tests.service.procs import wait_for

AGENTS = ("uav1", "uav2", "uav3")
TIME_SCALE = 5
#: The agent whose link is cut, on its way to its second task (T5, T6 or T7 as the rounds fall:
#: each is a flight of over a minute), and the cut [s of mission time].
CUT_AGENT, CUT_S = "uav2", 30.0
HEARTBEAT_TIMEOUT_S = 15.0
LOSS, DELAY_S = 0.2, 0.2


@dataclass
class Outcome:
    report: dict[str, Any]
    agents: dict[str, dict[str, Any]]
    relay: dict[str, int]
    cut_task: str


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Outcome]:
    folder = tmp_path_factory.mktemp("netns")
    locator = f"tcp/{COORDINATOR_IP}:7447"
    # Zenoh's own settings through its configuration file: a 3 s lease, so that the cut ends the
    # agent's session, as a 30 s cut does at 1x with the default lease of 10 s.
    config = folder / "zenoh.json5"
    config.write_text("{ transport: { link: { tx: { lease: 3000, keep_alive: 4 } } } }\n")
    mission = fleet_mission(
        folder,
        zenoh={
            "coordinator": {"listen": [locator]},
            "agents": {"connect": [locator]},
            "config_file": str(config),
            "reply_timeout_s": 2,
        },
        auction={"heartbeat_timeout_s": HEARTBEAT_TIMEOUT_S},
    )
    bed = NamespaceBed(len(AGENTS), folder)
    fleet = Fleet(folder)
    try:
        bed.say(f"loss {LOSS}")
        bed.say(f"delay {DELAY_S}")
        report = folder / "report.json"
        serve = fleet.serve(
            mission,
            "--time-scale",
            str(TIME_SCALE),
            "--exit-when-done",
            "--report",
            str(report),
            prefix=bed.exec_prefix(bed.coordinator),
        )
        procs = {
            name: fleet.agent(mission, name, prefix=bed.exec_prefix(bed.agent_ns(i)))
            for i, name in enumerate(AGENTS, start=1)
        }
        cut = procs[CUT_AGENT]
        pattern = re.compile(rf"{CUT_AGENT} started (\S+)")

        def second_start() -> str | None:
            started = [m.group(1) for line in cut.lines if (m := pattern.search(line))]
            return started[1] if len(started) > 1 else None

        cut_task = wait_for(second_start, 180, f"{CUT_AGENT} to start its second task")
        # Cut it once the coordinator knows it flies there (its Started report crossed the
        # lossy link): then the cut agent's task is one it was executing when it was lost.
        url = serve.wait_served() + f"/api/tasks/{cut_task}"
        wait_for(
            lambda: (
                (t := bed.get_json(bed.coordinator, url))
                and (t["status"], t["agent"]) == ("executing", CUT_AGENT)
            ),
            60,
            f"the coordinator to hear that {CUT_AGENT} flies to {cut_task}",
        )
        tun = bed.tuns[AGENTS.index(CUT_AGENT)]
        bed.say(f"cut {tun} on")
        time.sleep(CUT_S / TIME_SCALE)
        bed.say(f"cut {tun} off")
        assert serve.wait(240) == 0, serve.stderr[-3000:]
        for p in procs.values():
            assert p.wait(60) == 0, p.stderr[-3000:]
        stats = json.loads(bed.say("stats") or "{}")
        yield Outcome(
            report=json.loads(report.read_text()),
            agents={name: fleet.agent_report(name) for name in AGENTS},
            relay=stats,
            cut_task=cut_task,
        )
    finally:
        fleet.close()
        bed.close()


def _of(events: list[dict[str, Any]], kind: str, agent: str | None = None) -> list[dict[str, Any]]:
    return [e for e in events if e["type"] == kind and (agent is None or e.get("agent") == agent)]


def _out_of_contact(events: list[dict[str, Any]]) -> list[tuple[float, float | None]]:
    """The agent's times out of contact: (lost, restored or None), in order."""
    out: list[tuple[float, float | None]] = []
    for e in events:
        if e["type"] == "contact_lost":
            out.append((e["t_s"], None))
        elif e["type"] == "contact_restored" and out and out[-1][1] is None:
            out[-1] = (out[-1][0], e["t_s"])
    return out


def test_every_task_is_finished_exactly_once(flown: Outcome) -> None:
    report = flown.report
    assert {t["id"]: t["status"] for t in report["tasks"]} == {
        f"T{i}": "finished" for i in range(1, 8)
    }
    finished = Counter(e["task"] for e in _of(report["events"], "finished"))
    assert finished == Counter({f"T{i}": 1 for i in range(1, 8)})
    # Nor did two agents both fly one to its end: each agent's own record agrees, and the report
    # names the agent that finished it.
    done = Counter(tid for a in flown.agents.values() for tid, _ in a["finished"])
    assert done == finished
    for t in report["tasks"]:
        assert t["id"] in {tid for tid, _ in flown.agents[t["agent"]]["finished"]}


def test_no_agent_acts_on_an_award_twice(flown: Outcome) -> None:
    cancelled = Counter((e["agent"], e["task"]) for e in _of(flown.report["events"], "cancelled"))
    for name, agent in flown.agents.items():
        seqs = [seq for seq, _ in agent["applied"]]
        assert seqs == sorted(set(seqs)), f"{name} applied a message twice or out of order"
        assert not {seq for seq, _ in agent["ignored"]} - set(seqs), f"{name} ignored a new one"
        # The network repeated some (awards sent again until acknowledged): ignored, logged.
        assert len(_of(agent["events"], "stale_ignored")) == len(agent["ignored"])
        mine = Counter(tid for tid, _ in agent["finished"])
        preempted = Counter(e["task"] for e in _of(agent["events"], "preempted"))
        for tid, n in Counter(agent["started"]).items():
            assert mine[tid] <= 1, f"{name} finished {tid} twice"
            assert n - mine[tid] <= preempted[tid] + cancelled[(name, tid)], (name, tid)


def test_the_cut_agent_was_lost_kept_its_task_and_came_back(flown: Outcome) -> None:
    agent, events, task = flown.agents[CUT_AGENT], flown.report["events"], flown.cut_task
    # The agent's side: its longest time out of contact is the cut (it notices after the
    # heartbeat timeout), and it came back.
    windows = _out_of_contact(agent["events"])
    assert windows and all(end is not None for _, end in windows), windows
    start, end = max(windows, key=lambda w: (w[1] or 0) - w[0])
    assert end is not None and end - start >= CUT_S - HEARTBEAT_TIMEOUT_S
    # The coordinator's: lost, its task assumed done (assume_done: nobody else flies to it),
    # then recovered.
    assumed = [e for e in _of(events, "assumed_done", CUT_AGENT) if e["task"] == task]
    assert assumed, f"{task} was never assumed done"
    gone = assumed[0]["t_s"]
    assert [e for e in _of(events, "agent_lost", CUT_AGENT) if e["t_s"] == gone]
    assert [e for e in _of(events, "agent_recovered", CUT_AGENT) if e["t_s"] > gone]
    assert not [e for e in _of(events, "awarded") if e["task"] == task and e["t_s"] > gone]
    # It never let the task go (comm loss never aborts a task), and finished it, once.
    assert agent["started"].count(task) == 1
    assert not [e for e in _of(agent["events"], "preempted") if e["task"] == task]
    finish = dict(agent["finished"])[task]
    assert finish > start
    late = next(e for e in _of(events, "finished") if e["task"] == task)
    assert late["agent"] == CUT_AGENT
    assert late["data"].get("finished_at_s", late["t_s"]) == pytest.approx(finish)
    record = next(t for t in flown.report["tasks"] if t["id"] == task)
    assert (record["status"], record["agent"]) == ("finished", CUT_AGENT)


def test_the_relay_lost_and_delayed_packets_both_ways(flown: Outcome) -> None:
    relay = flown.relay
    for tun in ("t1", "t2", "t3"):
        for way in ("up", "down"):
            sent = relay[f"{tun} {way} packets"] - relay.get(f"{tun} {way} cut", 0)
            assert sent > 200
            # About a fifth of what the cut let through, at random (within four standard
            # deviations of 20 % for a few hundred packets).
            assert 0.12 * sent < relay.get(f"{tun} {way} dropped", 0) < 0.28 * sent
    cut = AGENTS.index(CUT_AGENT) + 1
    assert relay.get(f"t{cut} up cut", 0) > 0 and relay.get(f"t{cut} down cut", 0) > 0
    assert all(
        f"t{i} {way} cut" not in relay for i in (1, 2, 3) if i != cut for way in ("up", "down")
    )
