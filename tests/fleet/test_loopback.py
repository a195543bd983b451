"""A coordinator and three agent processes over Zenoh on loopback fly the field demo.

One mission, flown once for the module at ten times real time: ``serve --transport zenoh``
waits for the agents, lists them, and the three ``missionctl agent`` processes, each with its
own planner, map and simulated vehicle, fly the mission to the dry run's result. Meanwhile two
hostile peers join the network: a stranger, whose frames are sealed with another key or not at
all, and a replayer, who records frames and sends them again. Both are dropped and counted by
the coordinator and by the agent they aim at, and change nothing.

The mission is the field demo's but for its network timing: at ten times real time its 5 s
heartbeat timeout would be half a second of wall time, and a loaded machine stalls a process for
that long; 30 s (3 s of wall time) and a 5 s wait for bids keep a slow process from counting as
a lost one, while the auction itself is the dry run's.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import pytest

from missionctl.dry_run import run_mission
from missionctl.report import report_json
from missionctl.spec import load_mission
from tests.conftest import FIELD_DEMO, ROOT
from tests.fleet.procs import Fleet, fleet_mission, free_port, get_json
from tests.service.procs import wait_for

AGENTS = ("uav1", "uav2", "uav3")
TIME_SCALE = 10
#: Frames of each kind the intruders send.
COUNT = 5


def _intruder(role: str, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "tests.fleet.intruders", role, *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        text=True,
    )


@dataclass
class Outcome:
    report: dict[str, Any]
    agents: dict[str, dict[str, Any]]
    before_join: dict[str, Any]
    agents_before_join: list[dict[str, Any]]
    agents_joined: list[dict[str, Any]]
    serve_rc: int
    agent_rcs: dict[str, int]
    intruders: dict[str, str]
    dropped: dict[str, int]


@pytest.fixture(scope="module")
def dry() -> dict[str, Any]:
    """The field demo's dry run, the reference."""
    return dict(json.loads(report_json(run_mission(load_mission(FIELD_DEMO)))))


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Outcome]:
    folder = tmp_path_factory.mktemp("loopback")
    locator = f"tcp/127.0.0.1:{free_port()}"
    mission = fleet_mission(
        folder,
        zenoh={
            "coordinator": {"listen": [locator]},
            "agents": {"connect": [locator]},
            "reply_timeout_s": 5,
        },
        auction={"heartbeat_timeout_s": 30},
    )
    fleet = Fleet(folder)
    try:
        report = folder / "report.json"
        serve = fleet.serve(
            mission, "--time-scale", str(TIME_SCALE), "--exit-when-done", "--report", str(report)
        )
        url = serve.wait_served()
        before_join = get_json(url, "/api/mission")
        agents_before = get_json(url, "/api/agents")
        # uav1 listens too, so that peers on the mesh can reach it (the intruders do).
        uav1 = f"tcp/127.0.0.1:{free_port()}"
        procs = {
            name: fleet.agent(mission, name, *(["--listen", uav1] if name == "uav1" else []))
            for name in AGENTS
        }
        joined = wait_for(
            lambda: (v := get_json(url, "/api/agents")) and all(a["joined"] for a in v) and v,
            90,
            "every agent to join",
        )
        peers = [locator, uav1, "--prefix", "missionctl/field_demo", "--agent", "uav1"]
        intruders = {
            "stranger": _intruder("stranger", *peers, "--count", str(COUNT)),
            "replayer": _intruder("replayer", *peers, "--count", str(COUNT), "--after-s", "1"),
        }
        said = {role: p.communicate(timeout=90)[0].strip() for role, p in intruders.items()}
        dropped = get_json(url, "/api/mission")["dropped"]
        serve_rc = serve.wait(240)
        rcs = {name: p.wait(60) for name, p in procs.items()}
        yield Outcome(
            report=json.loads(report.read_text()),
            agents={name: fleet.agent_report(name) for name in AGENTS},
            before_join=before_join,
            agents_before_join=agents_before,
            agents_joined=joined,
            serve_rc=serve_rc,
            agent_rcs=rcs,
            intruders=said,
            dropped=dropped,
        )
    finally:
        fleet.close()


def test_serve_waits_for_its_agents_and_lists_them(flown: Outcome) -> None:
    assert flown.before_join["started"] is False
    assert flown.before_join["waiting_for"] == list(AGENTS)
    assert [(a["name"], a["joined"]) for a in flown.agents_before_join] == [
        (n, False) for n in AGENTS
    ]
    assert [(a["name"], a["joined"]) for a in flown.agents_joined] == [(n, True) for n in AGENTS]
    assert {e["agent"] for e in flown.report["events"] if e["type"] == "agent_joined"} == set(
        AGENTS
    )


def test_the_processes_end_with_the_mission(flown: Outcome) -> None:
    assert flown.serve_rc == 0
    assert flown.agent_rcs == dict.fromkeys(AGENTS, 0)
    assert {a["mission_state"] for a in flown.agents.values()} == {"finished"}


def _first_awards(events: list[dict[str, Any]]) -> dict[str, str]:
    first: dict[str, str] = {}
    for e in events:
        if e["type"] == "awarded":
            first.setdefault(e["agent"], e["task"])
    return first


def test_the_fleet_flies_the_dry_runs_mission(flown: Outcome, dry: dict[str, Any]) -> None:
    report = flown.report
    assert [(t["id"], t["status"]) for t in report["tasks"]] == [
        (t["id"], "finished") for t in dry["tasks"]
    ]
    # The first round, on the same bids from every agent, gives what the dry run gives. Later
    # rounds may not, on a loaded machine: in the dry run uav2 and uav3 finish T4 and T3 in one
    # step and one round shares T5 and T6 between them; a process that stalls makes one finish
    # come a few tenths of a second later, two rounds then hand them out one by one, and the
    # fleet flies another (as good) plan. On an idle machine the plans are the same.
    assert _first_awards(report["events"]) == _first_awards(dry["events"])
    # The same flights, a network's delays later: the bids of a round take a round trip. (Not
    # the same finish times: on a loaded machine a process that stalls for a second of wall time
    # starts ten mission seconds late, and T7, added at 116 s, then finds its agent elsewhere.)
    assert report["duration_s"] == pytest.approx(dry["duration_s"], rel=0.1)
    assert report["total_distance_m"] == pytest.approx(dry["total_distance_m"], rel=0.1)
    # What the coordinator heard of each agent's flight is what the agent measured itself.
    for a in report["agents"]:
        assert a["distance_m"] == pytest.approx(flown.agents[a["name"]]["distance_m"], abs=0.5)


def test_every_task_is_finished_once_and_no_award_is_acted_on_twice(flown: Outcome) -> None:
    finished = Counter(e["task"] for e in flown.report["events"] if e["type"] == "finished")
    assert finished == Counter({t["id"]: 1 for t in flown.report["tasks"]})
    done: Counter[str] = Counter()
    cancelled = Counter(
        (e["agent"], e["task"]) for e in flown.report["events"] if e["type"] == "cancelled"
    )
    for name, agent in flown.agents.items():
        seqs = [seq for seq, _ in agent["applied"]]
        assert seqs == sorted(set(seqs)), f"{name} applied a message twice or out of order"
        assert not {seq for seq, _ in agent["ignored"]} - set(seqs), f"{name} ignored a new one"
        mine = Counter(tid for tid, _ in agent["finished"])
        done.update(mine)
        # A task started and not finished was taken from the agent (a round that crossed its
        # Started report moved it, or the coordinator told it to drop it), never just dropped;
        # and no agent started a task again after finishing it.
        preempted = Counter(e["task"] for e in agent["events"] if e["type"] == "preempted")
        for tid, n in Counter(agent["started"]).items():
            assert n - mine[tid] <= preempted[tid] + cancelled[(name, tid)], (name, tid)
            assert mine[tid] <= 1
    assert finished == done


def test_the_traffic_is_a_few_hundred_bytes_per_second_per_agent(flown: Outcome) -> None:
    duration = flown.report["duration_s"]
    per_agent = flown.report["bytes_exchanged"] / duration / len(AGENTS)
    assert 20 < per_agent < 400
    for agent in flown.agents.values():
        own = sum(agent["bytes_out"].values()) + sum(agent["bytes_in"].values())
        assert own / duration < 400


def test_a_strangers_and_replayed_frames_are_dropped_and_counted(flown: Outcome) -> None:
    assert flown.intruders["stranger"] == f"sent {4 * COUNT}"
    replayed = int(flown.intruders["replayer"].split()[1])
    assert replayed >= 2  # at least a heartbeat of uav1's and an award to it
    # The coordinator: the stranger's heartbeats, sealed with its own key and not at all; and
    # uav1's own heartbeats sent again.
    assert flown.dropped["unauthenticated"] == 2 * COUNT
    assert flown.dropped["replayed"] >= 1
    assert flown.dropped["rejected"] == flown.dropped["misaddressed"] == 0
    # uav1: the stranger's awards, and its own awards sent again; the others heard nothing.
    uav1 = flown.agents["uav1"]["dropped"]
    assert uav1["unauthenticated"] == 2 * COUNT
    assert uav1["replayed"] >= 1
    assert flown.dropped["replayed"] + uav1["replayed"] == replayed
    for name in ("uav2", "uav3"):
        assert set(flown.agents[name]["dropped"].values()) == {0}
