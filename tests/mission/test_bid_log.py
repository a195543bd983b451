"""The event log summarizes each round's bids; ``log_bids`` (``run --log-bids``) keeps them all."""

from __future__ import annotations

import json

from missionctl.report import MissionReport
from missionctl.spec import Mission
from tests.conftest import FIELD_DEMO, CliRun
from tests.mission.conftest import RunFn


def test_each_round_has_one_summary_of_its_bids(nominal: MissionReport) -> None:
    summaries = [e for e in nominal.events if e.type == "bids"]
    assert [e.data["round"] for e in summaries] == list(range(1, nominal.rounds + 1))
    assert not [e for e in nominal.events if e.type == "bid"]
    first = summaries[0]
    # Round 1 of the field demo: three agents bid on the six tasks of t = 0, uav1 and uav3 on
    # the five that need no gas sensor.
    assert (first.data["bidders"], first.data["count"]) == (3, 16)
    task, cost = first.data["best"]["uav2"]
    assert task in {"T1", "T2", "T3", "T4", "T5", "T6"} and cost > 0


def test_log_bids_keeps_every_agents_bids(
    field_mission: Mission, run_field: RunFn, nominal: MissionReport
) -> None:
    full = run_field(field_mission, log_bids=True)
    bids = [e for e in full.events if e.type == "bid"]
    by_round: dict[int, int] = {}
    for e in bids:
        by_round[e.data["round"]] = by_round.get(e.data["round"], 0) + len(e.data["bids"])
    summaries = {e.data["round"]: e.data for e in full.events if e.type == "bids"}
    assert by_round == {r: s["count"] for r, s in summaries.items() if s["count"]}
    for e in bids:  # each summary's best bid is the least of that agent's bids
        least = min(e.data["bids"].items(), key=lambda kv: kv[1])
        assert summaries[e.data["round"]]["best"][e.agent][1] == least[1]
    # Nothing else changes.
    assert [e for e in full.events if e.type != "bid"] == list(nominal.events)


def test_run_log_bids_flag(cli: CliRun) -> None:
    code, out, err = cli("run", str(FIELD_DEMO), "--json", "--log-bids")
    assert code == 0, err
    types = {e["type"] for e in json.loads(out)["events"]}
    assert {"bid", "bids"} <= types
