"""The policy registry is the one list of policies: schema, model, CLI and plugins follow it."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator

import pytest

from missionctl.allocation import (
    Allocation,
    AllocationPolicy,
    RoundProblem,
    policy_names,
    policy_schema,
    register_policy,
    registered_policies,
    unregister_policy,
)
from missionctl.errors import AllocationError
from tests.conftest import FIELD_DEMO, ROOT, CliRun


def _builtin_schema() -> dict[str, object]:
    """``policy_schema()`` of the package's own policies (a test's own one left out)."""
    builtin = {
        n for n, c in registered_policies().items() if c.__module__.startswith("missionctl.")
    }
    schema = policy_schema()
    assert set(schema["enum"]) >= builtin  # type: ignore[arg-type]
    if set(schema["enum"]) == builtin:  # type: ignore[arg-type]
        return schema
    raise AssertionError("a test policy is still registered")


def test_the_schema_enum_and_description_are_the_registry() -> None:
    doc = json.loads((ROOT / "schemas" / "mission.schema.json").read_text(encoding="utf-8"))
    prop = doc["$defs"]["auction"]["properties"]["policy"]
    expected = _builtin_schema()
    assert prop == expected, (
        "schemas/mission.schema.json auction.policy differs from the policy registry; set it to "
        f"{json.dumps(expected, indent=2)} and run `python -m missionctl.spec.formatdoc "
        "docs/formats.md`"
    )


def test_importing_the_policy_module_alone_registers_every_builtin_policy() -> None:
    # The built-in policies are imported with the package, not from inside policy.py.
    code = "from missionctl.allocation.policy import policy_names; print(','.join(policy_names()))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ",".join(policy_names())
    assert {"reactive", "bundle", "local", "tour", "greedy"} <= set(policy_names())


def test_cli_help_lists_every_registered_policy(cli: CliRun) -> None:
    for command in ("plan", "run"):
        code, out, _ = cli(command, "--help")
        assert code == 0
        flat = " ".join(out.split())
        for name, cls in registered_policies().items():
            assert f"{name}: {' '.join(cls.summary.split())}" in flat, (command, name)


def test_an_unregistered_policy_is_a_usage_error(cli: CliRun) -> None:
    code, _, err = cli("plan", str(FIELD_DEMO), "--policy", "auctioneer")
    assert code == 2
    assert f"'auctioneer' is not one of {', '.join(policy_names())}" in " ".join(err.split())


def test_registration_refuses_a_taken_name_and_a_missing_summary() -> None:
    class Twin(AllocationPolicy):
        name = "reactive"
        summary = "a second reactive"

        def allocate(self, problem: RoundProblem) -> Allocation:
            raise NotImplementedError

    class Mute(AllocationPolicy):
        name = "mute"

        def allocate(self, problem: RoundProblem) -> Allocation:
            raise NotImplementedError

    with pytest.raises(AllocationError, match=r"^policy name 'reactive' is empty or already"):
        register_policy(Twin)
    with pytest.raises(AllocationError, match=r"^policy 'mute' has no summary"):
        register_policy(Mute)
    assert "mute" not in policy_names()
    with pytest.raises(AllocationError, match=r"^policy 'mute' is not registered$"):
        unregister_policy("mute")


class _OneDrone(AllocationPolicy):
    """Every task to uav3 in announced order, except what uav3 cannot do, which goes to uav2."""

    name = "test_one_drone"
    summary = "uav3 takes every task it can, in order"
    plans_queues = True
    calls = 0

    def allocate(self, problem: RoundProblem) -> Allocation:
        type(self).calls += 1
        queues: dict[str, list[str]] = {a.name: [] for a in problem.agents}
        rows = {a.name: i for i, a in enumerate(problem.agents)}
        for j, task in enumerate(problem.tasks):
            for name in ("uav3", "uav2"):
                if name in rows and problem.lengths_m[rows[name], j] < float("inf"):
                    queues[name].append(task.id)
                    break
        return Allocation({k: tuple(v) for k, v in queues.items()}, "cost", 0.0)


@pytest.fixture
def one_drone() -> Iterator[type[_OneDrone]]:
    register_policy(_OneDrone)
    _OneDrone.calls = 0
    yield _OneDrone
    unregister_policy(_OneDrone.name)


def test_a_policy_defined_in_a_test_runs_a_mission_end_to_end(
    cli: CliRun, one_drone: type[_OneDrone]
) -> None:
    code, out, err = cli("run", str(FIELD_DEMO), "--policy", one_drone.name, "--json")
    assert code == 0, err
    report = json.loads(out)
    done = {a["name"]: a["tasks"] for a in report["agents"]}
    # T4 needs the gas sensor only uav2 carries; T7 is added at 116 s and joins uav3's queue.
    assert done == {"uav1": [], "uav2": ["T4"], "uav3": ["T1", "T2", "T3", "T5", "T6", "T7"]}
    assert all(t["finished_s"] is not None for t in report["tasks"])
    assert one_drone.calls == report["rounds"] > 1
