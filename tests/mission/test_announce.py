"""What a round announces: the change since the last round, the whole pool to an agent that
missed it, and, in a large mission under a one-step policy, bids on each agent's cheapest only."""

from __future__ import annotations

from collections import Counter
from typing import Any

import pytest

from missionctl.dry_run import dry_run
from missionctl.mission import MissionRun
from missionctl.mission.views import CLOSED
from missionctl.protocol import Announce, Bid, Message
from missionctl.spec import Fault, Mission
from missionctl.transport.base import BROADCAST


def _record(run: MissionRun) -> list[tuple[Message, str]]:
    """Every message the coordinator sends, with its address."""
    sent: list[tuple[Message, str]] = []
    endpoint = run.coordinator.endpoint
    send = endpoint.send

    def spy(message: Message, to: str) -> None:
        sent.append((message, to))
        send(message, to)

    endpoint.send = spy  # type: ignore[method-assign]
    return sent


def _check_index(run: MissionRun) -> None:
    """The coordinator's pool index says what a pass over every task would."""
    index, tasks = run.coordinator._index, run.coordinator.tasks
    assert index.open == {t for t, r in tasks.items() if r.status == "open"}
    assert index.live == {t for t, r in tasks.items() if r.status not in CLOSED}
    assert index.reassigning == {
        t for t, r in tasks.items() if r.reassign_at_s is not None and not r.closed
    }
    held: dict[str, set[str]] = {}
    for t, r in tasks.items():
        if r.agent is not None and not r.closed:
            held.setdefault(r.agent, set()).add(t)
    assert {a: s for a, s in index.held.items() if s} == held


def _fly(run: MissionRun) -> None:
    while not run.done:
        run.step()
        _check_index(run)
        if not run.done:
            run.advance()


@pytest.fixture
def faulted(field_mission: Mission, field_map: object, field_planner: object) -> Any:
    run = dry_run(
        field_mission,
        voxel_map=field_map,  # type: ignore[arg-type]
        planner=field_planner,  # type: ignore[arg-type]
        faults=[
            Fault(agent="uav1", comm_loss_s=(20.0, 60.0)),
            Fault(agent="uav3", fail_at_s=90.0),
        ],
    )
    sent = _record(run)
    _fly(run)
    return run, sent


def test_a_round_announces_the_change_and_a_returning_agent_gets_the_whole_pool(
    faulted: Any,
) -> None:
    run, sent = faulted
    announces = [(m, to) for m, to in sent if isinstance(m, Announce)]
    first, to = announces[0]
    assert (first.since, to, len(first.tasks)) == (0, BROADCAST, 6)
    deltas = [m for m, to in announces if to == BROADCAST and m.since]
    assert deltas and all(len(m.tasks) < 6 for m in deltas)
    numbers = [m.round for m, _ in announces]
    for m in deltas:  # a change is always to the announce before it
        assert m.since == max(n for n in numbers if n < m.round)
    # uav1 was out of contact from 20 to 60 s: back, it is sent the whole pool alone.
    whole = [m for m, to in announces if to == "uav1" and m.since == 0]
    assert whole
    report = run.report()
    finished = Counter(e.task for e in report.events if e.type == "finished")
    assert set(finished.values()) == {1}


def test_a_large_mission_bids_on_each_agents_cheapest_only(
    field_mission: Mission, field_map: object, field_planner: object, monkeypatch: Any
) -> None:
    import missionctl.allocation.reactive as reactive

    monkeypatch.setattr(reactive, "BOUNDED_BIDS_FROM", 0)
    run = dry_run(field_mission, voxel_map=field_map, planner=field_planner)  # type: ignore[arg-type]
    bids: list[Bid] = []
    for agent in run.agents.values():
        agent.endpoint.send = (  # type: ignore[method-assign]
            lambda m, to, send=agent.endpoint.send: (
                bids.append(m) if isinstance(m, Bid) else None,
                send(m, to),
            )[1]
        )
    sent = _record(run)
    _fly(run)
    report = run.report()
    assert {t.status for t in report.tasks} == {"finished"}
    finished = Counter(e.task for e in report.events if e.type == "finished")
    assert set(finished.values()) == {1}
    announces = [m for m, _ in sent if isinstance(m, Announce)]
    assert {m.best for m in announces} == {3}  # one per agent
    assert bids and max(len(b.lengths_m) for b in bids) <= 3
    # Agents that keep a task in execution are told so, and make no bid that round.
    kept = [(m.round, name) for m in announces for name in m.keep]
    assert kept
    for round_, name in kept:
        assert all(not b.lengths_m for b in bids if b.round == round_ and b.agent == name)
