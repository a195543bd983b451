"""Cross-reference checks and model building for ``Mission`` documents."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from missionctl.errors import Location
from missionctl.files import input_problem
from missionctl.spec.checks import duplicate_problems
from missionctl.spec.model import (
    Agent,
    AuctionSettings,
    CapabilityLibrary,
    CommsNode,
    DefaultBehaviour,
    Fault,
    FreeSpaceSpec,
    GeneratorSpec,
    MapSpec,
    Mission,
    RiskParams,
    StopSettings,
    Task,
    Vec3,
    ZenohEndpoints,
    ZenohSettings,
)
from missionctl.spec.schema import did_you_mean
from missionctl.spec.yamlio import Document

__all__ = [
    "build_map_spec",
    "build_mission",
    "check_mission",
    "check_mission_goals",
    "is_file",
    "resolve",
]

#: Map files that are already voxel maps; anything else is voxelized and needs ``resolution_m``.
VOXEL_SUFFIXES = {".npz", ".bt", ".ot"}


def resolve(doc: Document, relative: str) -> Path:
    """A path written in a document, relative to that document's folder.

    It stays relative when the document's path is, so that messages show the path a user would
    type (``capability_libraries/px4_quadrotor.yaml``, not ``examples/m/../../capability...``).
    """
    if Path(relative).is_absolute():
        return Path(relative)
    return Path(os.path.normpath(doc.path.parent / relative))


def is_file(path: Path) -> bool:
    """Whether a path written in a document names a regular file (never an error, for any text)."""
    return input_problem(path) is None


def _file_problem(field: str, written: str, target: Path) -> str | None:
    """Why the file a document names cannot be read, before anything opens it, or None."""
    problem = input_problem(target)
    if problem is None:
        return None
    if problem == "file not found":
        return f"{field}: file not found: {written}"
    return f"{field}: '{written}' {problem}"


def _ceiling_problem(
    i: int, agent: dict[str, Any], map_section: dict[str, Any]
) -> tuple[tuple[str | int, ...], str] | None:
    """An agent whose take-off climbs above the flight ceiling the document sets for it."""
    if "ceiling_m" in agent:
        limit, where = agent["ceiling_m"], f"agents[{i}].ceiling_m"
        field: tuple[str | int, ...] = ("agents", i, "ceiling_m")
    elif "ceiling_m" in map_section:
        limit, where, field = map_section["ceiling_m"], "map.ceiling_m", ("map", "ceiling_m")
    else:
        return None  # the map's own default is known only once it is loaded
    takeoff = agent.get("takeoff_height_m", 1.5)
    if not takeoff > limit:
        return None
    if "takeoff_height_m" in agent:
        field = ("agents", i, "takeoff_height_m")
    return (
        field,
        f"agents[{i}].takeoff_height_m: {takeoff:g} m climbs above the flight ceiling of "
        f"{limit:g} m ({where}); the agent could not take off",
    )


def check_mission(doc: Document) -> list[tuple[Location, str]]:
    """Problems beyond the schema, in the parts that passed it. Libraries are checked by the
    caller."""
    problems: list[tuple[Location, str]] = []

    def add(path: tuple[str | int, ...], message: str) -> None:
        problems.append((doc.location(path), message))

    m = doc.section("map")
    if m is not None:
        if "file" in m and "generator" in m:
            add(("map", "generator"), "map: give either 'file' or 'generator', not both")
        elif "file" not in m and "generator" not in m:
            add(("map",), "map: give either 'file' or 'generator'")
        if "file" in m:
            target = resolve(doc, m["file"])
            problem = _file_problem("map.file", m["file"], target)
            if problem is not None:
                add(("map", "file"), problem)
            elif target.suffix.lower() not in VOXEL_SUFFIXES and "resolution_m" not in m:
                add(
                    ("map", "file"),
                    f"map.file: '{m['file']}' must be voxelized; add map.resolution_m",
                )

    agents = doc.items("agents")
    # "No agent has ..." is only a fact when every agent passed the schema.
    all_agents = doc.complete("agents")
    problems += duplicate_problems(doc, "agents", "name", "agent name")
    problems += duplicate_problems(doc, "tasks", "id", "task id")
    names = {agent["name"] for _, agent in agents}
    capabilities: set[str] = set()
    system_ids: dict[int, str] = {}
    for i, agent in agents:
        capabilities.update(agent.get("capabilities", []))
        sysid = agent.get("system_id")
        if sysid is not None:
            if sysid in system_ids:
                add(
                    ("agents", i, "system_id"),
                    f"agents[{i}].system_id: duplicate system id {sysid} "
                    f"(also agent '{system_ids[sysid]}')",
                )
            system_ids[sysid] = agent["name"]
        problem = _file_problem(
            f"agents[{i}].library", agent["library"], resolve(doc, agent["library"])
        )
        if problem is not None:
            add(("agents", i, "library"), problem)
        ceiling = _ceiling_problem(i, agent, m if isinstance(m, dict) else {})
        if ceiling is not None:
            add(*ceiling)

    for i, task in doc.items("tasks"):
        req = task.get("requires")
        if req is not None and req not in capabilities and all_agents:
            have = ", ".join(sorted(capabilities)) or "none"
            add(
                ("tasks", i, "requires"),
                f"tasks[{i}].requires: no agent has capability '{req}'"
                f"{did_you_mean(req, capabilities)} (agents have: {have})",
            )
        cancel = task.get("cancel_at_s")
        if cancel is not None and cancel < task.get("added_at_s", 0):
            add(
                ("tasks", i, "cancel_at_s"),
                f"tasks[{i}].cancel_at_s: {cancel} is before added_at_s {task['added_at_s']}",
            )

    zenoh = (doc.section("comms") or {}).get("zenoh") or {}
    if isinstance(zenoh, dict) and isinstance(zenoh.get("config_file"), str):
        written = zenoh["config_file"]
        problem = _file_problem("comms.zenoh.config_file", written, resolve(doc, written))
        if problem is not None:
            add(("comms", "zenoh", "config_file"), problem)

    for i, fault in doc.items("faults"):
        who = fault["agent"]
        if who not in names and all_agents:
            add(
                ("faults", i, "agent"),
                f"faults[{i}].agent: unknown agent '{who}'{did_you_mean(who, names)}",
            )
        if "fail_at_s" not in fault and "comm_loss_s" not in fault:
            add(("faults", i), f"faults[{i}]: give 'fail_at_s' or 'comm_loss_s'")
        window = fault.get("comm_loss_s")
        if window is not None and window[1] <= window[0]:
            add(
                ("faults", i, "comm_loss_s"),
                f"faults[{i}].comm_loss_s: end {window[1]} must be after start {window[0]}",
            )
    return problems


def check_mission_goals(
    doc: Document, libraries: dict[int, CapabilityLibrary]
) -> list[tuple[Location, str]]:
    """Every task type and the default behaviour must be achievable by some agent's library.

    ``libraries`` holds the libraries that loaded, by agent index. A task type is only checked
    when every agent's library is there: any of them might achieve it.
    """
    problems: list[tuple[Location, str]] = []
    if not libraries:
        return problems
    every = doc.complete("agents") and len(libraries) == len(doc.data.get("agents", []))
    for i, task in doc.items("tasks") if every else []:
        ttype = task.get("type", "inspect")
        if not any(
            set(lib.goal_for_task_type(ttype)) <= lib.produced_conditions
            for lib in libraries.values()
        ):
            goal = " and ".join(next(iter(libraries.values())).goal_for_task_type(ttype))
            problems.append(
                (
                    doc.location(("tasks", i, "type") if "type" in task else ("tasks", i)),
                    f"tasks[{i}]: no agent's library achieves the goal '{goal}' of task type "
                    f"'{ttype}'",
                )
            )
    for i, lib in libraries.items():
        missing = [c for c in lib.default_goal if c not in lib.produced_conditions]
        if missing:
            problems.append(
                (
                    doc.location(("agents", i, "library")),
                    f"agents[{i}].library: library '{lib.name}' cannot achieve the default "
                    f"behaviour goal '{missing[0]}' (return home and land); add an action for it "
                    f"or set goals.default",
                )
            )
    return problems


def _vec(value: Any) -> Vec3:
    return (float(value[0]), float(value[1]), float(value[2]))


def _endpoints(data: Any, default: ZenohEndpoints) -> ZenohEndpoints:
    if data is None:
        return default
    return ZenohEndpoints(
        listen=tuple(data.get("listen", ())), connect=tuple(data.get("connect", ()))
    )


def _zenoh(doc: Document, data: Any) -> ZenohSettings:
    base = ZenohSettings()
    if data is None:
        return base
    return ZenohSettings(
        mode=data.get("mode", base.mode),
        coordinator=_endpoints(data.get("coordinator"), base.coordinator),
        agents=_endpoints(data.get("agents"), base.agents),
        multicast_scouting=bool(data.get("multicast_scouting", base.multicast_scouting)),
        config_file=resolve(doc, data["config_file"]) if "config_file" in data else None,
        security=data.get("security", base.security),
        key_env=data.get("key_env", base.key_env),
        prefix=data.get("prefix"),
        reply_timeout_s=float(data.get("reply_timeout_s", base.reply_timeout_s)),
    )


def build_map_spec(doc: Document) -> MapSpec:
    """The typed ``map:`` section of a document whose map section passed all checks."""
    m = doc.data["map"]
    risk = m.get("risk", {})
    free = m.get("free_space", {})
    gen = m.get("generator")
    return MapSpec(
        file=resolve(doc, m["file"]).resolve() if "file" in m else None,
        generator=GeneratorSpec(
            type=gen["type"],
            seed=int(gen["seed"]),
            size_m=_vec(gen["size_m"]) if "size_m" in gen else None,
            resolution_m=float(gen.get("resolution_m", 0.5)),
        )
        if gen
        else None,
        resolution_m=float(m["resolution_m"]) if "resolution_m" in m else None,
        risk=RiskParams(
            radius_m=float(risk.get("radius_m", 2.0)),
            unknown_cost=float(risk.get("unknown_cost", 10.0)),
            distance_cost=float(risk.get("distance_cost", 1.0)),
        ),
        free_space=FreeSpaceSpec(
            enclosure=free.get("enclosure", "auto"),
            open_top_height_m=float(free.get("open_top_height_m", 3.0)),
            gap_voxels=int(free.get("gap_voxels", 1)),
        ),
        ceiling_m=float(m["ceiling_m"]) if "ceiling_m" in m else None,
    )


def build_mission(doc: Document, libraries: dict[int, CapabilityLibrary]) -> Mission:
    """The typed mission of a document that passed all checks."""
    data = doc.data
    map_spec = build_map_spec(doc)
    agents = tuple(
        Agent(
            name=a["name"],
            library=libraries[i],
            start_m=_vec(a["start_m"]),
            speed_mps=float(a["speed_mps"]),
            vertical_speed_mps=float(a.get("vertical_speed_mps", 1.0)),
            takeoff_height_m=float(a.get("takeoff_height_m", 1.5)),
            capabilities=frozenset(a.get("capabilities", [])),
            cost_scale=float(a.get("cost_scale", 1.0)),
            link=a.get("link"),
            system_id=int(a["system_id"]) if "system_id" in a else None,
            ceiling_m=float(a["ceiling_m"]) if "ceiling_m" in a else None,
        )
        for i, a in enumerate(data["agents"])
    )
    tasks = tuple(
        Task(
            id=t["id"],
            location_m=_vec(t["location_m"]),
            type=t.get("type", "inspect"),
            dwell_s=float(t.get("dwell_s", 5.0)),
            requires=t.get("requires"),
            priority=float(t.get("priority", 0)),
            added_at_s=float(t.get("added_at_s", 0)),
            cancel_at_s=float(t["cancel_at_s"]) if "cancel_at_s" in t else None,
        )
        for t in data.get("tasks", [])
    )
    a = data.get("auction", {})
    realloc = a.get("reallocation", {})
    auction = AuctionSettings(
        rate_hz=float(a.get("rate_hz", 0.2)),
        policy=a.get("policy", "reactive"),
        bid=a.get("bid", "distance"),
        objective=a.get("objective", "makespan"),
        radius_m=float(a["radius_m"]) if "radius_m" in a else None,
        k_nearest=int(a["k_nearest"]) if "k_nearest" in a else None,
        priority_weight=float(a.get("priority_weight", 0)),
        plan_budget_ms=float(a.get("plan_budget_ms", 200)),
        preempt=bool(a.get("preempt", False)),
        reallocation=realloc.get("policy", "assume_done"),
        reallocation_timeout_s=float(realloc.get("timeout_s", 30)),
        heartbeat_timeout_s=float(a.get("heartbeat_timeout_s", 5)),
    )
    db = data.get("default_behaviour", {})
    stop = data.get("stop", {})
    comms = tuple(
        CommsNode(
            position_m=_vec(n["position_m"]), range_m=float(n["range_m"]), name=n.get("name", "")
        )
        for n in data.get("comms", {}).get("nodes", [])
    )
    zenoh = _zenoh(doc, data.get("comms", {}).get("zenoh"))
    faults = tuple(
        Fault(
            agent=f["agent"],
            fail_at_s=float(f["fail_at_s"]) if "fail_at_s" in f else None,
            comm_loss_s=(float(f["comm_loss_s"][0]), float(f["comm_loss_s"][1]))
            if "comm_loss_s" in f
            else None,
        )
        for f in data.get("faults", [])
    )
    return Mission(
        name=data["name"],
        map=map_spec,
        agents=agents,
        tasks=tasks,
        auction=auction,
        default_behaviour=DefaultBehaviour(idle_timeout_s=float(db.get("idle_timeout_s", 30))),
        stop=StopSettings(
            action=stop.get("action", "return_home"),
            hold_s=float(stop.get("hold_s", 5)),
            settle_timeout_s=float(stop.get("settle_timeout_s", 120)),
        ),
        comms_nodes=comms,
        zenoh=zenoh,
        faults=faults,
        signing_key_env=data.get("mavlink", {}).get("signing_key_env"),
        require_signing=bool(data.get("mavlink", {}).get("require_signing", False)),
        source=doc.path,
    )
