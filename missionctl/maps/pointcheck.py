"""Every start and task point of a mission against its map, one located line per bad point.

``validate`` (on the parts of a document that passed the schema), ``plan`` (as warnings) and
``run`` (as an error, before anything flies) print the same line for the same point::

    mission.yaml:23:18: tasks[2].location_m: (9.00, 4.00, 2.00) is inside rock, 1.2 m from ...

The cause comes from :mod:`missionctl.maps.diagnosis`; the ``FILE:LINE:COLUMN`` from the mission
file's marks.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from missionctl.errors import Location, MapError
from missionctl.maps.cache import MapCache
from missionctl.maps.ceiling import default_ceiling_m, effective_ceiling_m
from missionctl.maps.diagnosis import PointProblem, diagnose_points
from missionctl.maps.voxelmap import VoxelMap
from missionctl.spec.loader import (
    LibraryCheck,
    ValidationReport,
    locate_fields,
    validate_paths,
)
from missionctl.spec.mission import VOXEL_SUFFIXES, build_map_spec, is_file, resolve
from missionctl.spec.model import MapSpec, Mission, RiskParams, Task, Vec3
from missionctl.spec.yamlio import Document, FieldPath, format_path

__all__ = [
    "MapPointCheck",
    "NamedPoint",
    "Reachability",
    "bad_points",
    "located_lines",
    "mission_points",
    "point_lines",
    "task_ceiling_m",
    "task_point_ceiling_m",
    "validate_with_map",
]


@dataclass(frozen=True)
class NamedPoint:
    """A point a mission uses: whose it is (``label``, "task 'T3'"), where it is written
    (``field``, ``("tasks", 3, "location_m")``; None for a task added during the run), and the
    flight ceiling that applies to it (None: none)."""

    point_m: Vec3
    label: str
    field: FieldPath | None = None
    ceiling_m: float | None = None


#: Whether a goal can be reached from any of some starts, each flown under its own ceiling
#: (``(start, ceiling_m)``), on a map with a risk model: the planning layer's answer
#: (:class:`missionctl.planning.reach.ReachCheck`), which the maps layer cannot build.
Reachability = Callable[[VoxelMap, RiskParams, Sequence[tuple[Vec3, float | None]], Vec3], bool]


def task_ceiling_m(ceilings: Sequence[float | None]) -> float | None:
    """The ceiling of a task, from the ceilings of the agents that can do it: the highest, as
    any of them may fly it; None (no ceiling) if one of them has none, or if none can do it."""
    if not ceilings or any(c is None for c in ceilings):
        return None
    return max(c for c in ceilings if c is not None)


def task_point_ceiling_m(mission: Mission, voxel_map: VoxelMap, task: Task) -> float | None:
    """The flight ceiling a task's point is checked against: :func:`task_ceiling_m` of the
    agents that can do it, or the map's ceiling if none can."""
    able = [a for a in mission.agents if task.requires is None or task.requires in a.capabilities]
    if not able:
        return effective_ceiling_m(voxel_map, mission.map)
    return task_ceiling_m([effective_ceiling_m(voxel_map, mission.map, a) for a in able])


def mission_points(
    mission: Mission, voxel_map: VoxelMap, added: Sequence[Task] = ()
) -> list[NamedPoint]:
    """Every agent's start and every task's location, then the tasks ``added`` during the run,
    each with its ceiling (:func:`~missionctl.maps.ceiling.effective_ceiling_m`)."""
    points = [
        NamedPoint(
            a.start_m,
            f"agent '{a.name}'",
            ("agents", i, "start_m"),
            effective_ceiling_m(voxel_map, mission.map, a),
        )
        for i, a in enumerate(mission.agents)
    ]
    points += [
        NamedPoint(
            t.location_m,
            f"task '{t.id}'",
            ("tasks", i, "location_m"),
            task_point_ceiling_m(mission, voxel_map, t),
        )
        for i, t in enumerate(mission.tasks)
    ]
    points += [
        NamedPoint(
            t.location_m, f"added task '{t.id}'", None, task_point_ceiling_m(mission, voxel_map, t)
        )
        for t in added
    ]
    return points


def _document_points(doc: Document, voxel_map: VoxelMap) -> list[NamedPoint]:
    """The starts and task locations of the parts of a mission document that passed the schema,
    with their ceilings as :func:`mission_points` gives them (a task's only when every agent
    passed: a failed one might fly higher)."""
    m = doc.data["map"]
    map_ceiling = m.get("ceiling_m")
    if map_ceiling is None:
        map_ceiling = default_ceiling_m(voxel_map)
    agents = doc.items("agents")
    own = {i: (float(a["ceiling_m"]) if "ceiling_m" in a else map_ceiling) for i, a in agents}
    points: list[NamedPoint] = []
    for i, agent in agents:
        x, y, z = (float(v) for v in agent["start_m"])
        points.append(NamedPoint((x, y, z), "", ("agents", i, "start_m"), own[i]))
    for i, task in doc.items("tasks"):
        x, y, z = (float(v) for v in task["location_m"])
        able = _able(agents, task)
        if not doc.complete("agents"):
            ceiling = None
        elif able:
            ceiling = task_ceiling_m([own[j] for j in able])
        else:
            ceiling = map_ceiling
        points.append(NamedPoint((x, y, z), "", ("tasks", i, "location_m"), ceiling))
    return points


def _able(agents: Sequence[tuple[int, Any]], task: Any) -> list[int]:
    """The indices of the agents (of a document) that can do a task."""
    req = task.get("requires")
    return [j for j, a in agents if req is None or req in a.get("capabilities", [])]


def _unreachable_tasks(
    doc: Document,
    voxel_map: VoxelMap,
    points: Sequence[NamedPoint],
    bad: set[FieldPath | None],
    reach: Reachability,
) -> list[tuple[Location, str]]:
    """Tasks whose point is usable but lies in free space walled off from the start of every
    agent that can do them: ``run`` would refuse them, so ``validate`` does. Agents whose start
    is itself bad (reported already) are left out; so is a task none of the others can do."""
    agents = doc.items("agents")
    start = {p.field[1]: p for p in points if p.field is not None and p.field[0] == "agents"}
    risk = build_map_spec(doc).risk
    problems: list[tuple[Location, str]] = []
    for i, task in doc.items("tasks"):
        where: FieldPath = ("tasks", i, "location_m")
        able = [j for j in _able(agents, task) if ("agents", j, "start_m") not in bad]
        if where in bad or not able:
            continue
        goal = next(p.point_m for p in points if p.field == where)
        starts = [(start[j].point_m, start[j].ceiling_m) for j in able]
        if not reach(voxel_map, risk, starts, goal):
            names = ", ".join(str(a["name"]) for j, a in agents if j in able)
            point = ", ".join(f"{c:.2f}" for c in goal)
            problems.append(
                (
                    doc.location(where),
                    f"{format_path(where)}: task '{task['id']}' at ({point}) cannot be reached "
                    f"from the start of any agent that can do it ({names}): its free space is "
                    "walled off from theirs",
                )
            )
    return problems


def bad_points(
    voxel_map: VoxelMap, points: Sequence[NamedPoint]
) -> list[tuple[NamedPoint, PointProblem]]:
    """Each point that cannot be used, with why (:func:`diagnose_points`), in order."""
    problems = diagnose_points(
        voxel_map, [p.point_m for p in points], ceiling_m=[p.ceiling_m for p in points]
    )
    return [(p, problem) for p, problem in zip(points, problems, strict=True) if problem]


def located_lines(
    bad: Sequence[tuple[NamedPoint, PointProblem]], source: Path | None = None
) -> list[str]:
    """``[FILE:LINE:COLUMN: ]FIELD: cause`` for each of :func:`bad_points`.

    ``source`` is the mission file the fields are written in; without it (or for a field the
    file does not have) a line starts with the field or label.
    """
    fields = [p.field for p, _ in bad if p.field is not None]
    located = iter(locate_fields(source, fields) if source is not None and fields else [])
    lines = []
    for p, problem in bad:
        loc = next(located, None) if p.field is not None else None
        if p.field is None:
            lines.append(f"{p.label}: {problem}")
        elif loc is None:
            lines.append(f"{format_path(p.field)} ({p.label}): {problem}")
        else:  # exactly validate's line
            lines.append(f"{loc.prefix()}: {format_path(p.field)}: {problem}")
    return lines


def point_lines(
    voxel_map: VoxelMap, points: Sequence[NamedPoint], source: Path | None = None
) -> list[str]:
    """:func:`located_lines` of the :func:`bad_points` among ``points``."""
    return located_lines(bad_points(voxel_map, points), source)


@dataclass
class MapPointCheck:
    """``validate``'s check of a mission's points against its map (a :data:`MissionCheck`).

    The map is had as ``plan`` and ``run`` have it, without their cost where that is large: a
    ``.npz`` or OctoMap is read, a generator runs (through ``cache``, the user's map cache, so
    that ``plan`` and ``run`` find it there too), and a mesh, point cloud or SDF world is taken
    from the cache if ``plan`` or ``run`` imported it before with the same starts. A scan that
    was never imported is not voxelized here (that can take minutes): the mission is noted as
    not checked. Each map is loaded once per run, however many missions share it.
    """

    cache: MapCache | None = None
    notes: list[str] = field(default_factory=list)
    #: With it, also a task walled off from every agent that can do it.
    reach: Reachability | None = None
    _maps: dict[tuple[MapSpec, tuple[Vec3, ...]], VoxelMap | None] = field(
        default_factory=dict, repr=False
    )

    def __call__(self, doc: Document) -> list[tuple[Location, str]]:
        m = doc.section("map")
        if not isinstance(m, dict) or ("file" in m) == ("generator" in m):
            return []  # failed the schema, or already reported by check_mission
        where: FieldPath = ("map", "file") if "file" in m else ("map", "generator")
        scan = False
        if "file" in m:
            target = resolve(doc, m["file"])
            if not is_file(target):
                return []  # reported by check_mission
            scan = target.suffix.lower() not in VOXEL_SUFFIXES
            if scan and "resolution_m" not in m:
                return []  # reported by check_mission
        seeds: tuple[Vec3, ...] = ()
        if scan:
            if not doc.complete("agents"):
                self._note(
                    doc,
                    where,
                    "its free space is filled from every agent's start, and "
                    "an agent failed the schema",
                )
                return []
            seeds = tuple(
                (float(a["start_m"][0]), float(a["start_m"][1]), float(a["start_m"][2]))
                for _, a in doc.items("agents")
            )
        try:
            voxel_map = self._load(build_map_spec(doc), seeds, scan=scan)
        except MapError as exc:
            return [(doc.location(where), f"{format_path(where)}: {exc}")]
        if voxel_map is None:
            self._note(
                doc,
                where,
                f"'{m['file']}' has not been imported with these starts yet (validate does not "
                "voxelize scans; `missionctl plan` or `run` imports it once, into the map cache)",
            )
            return []
        points = _document_points(doc, voxel_map)
        bad = bad_points(voxel_map, points)
        problems = [
            (doc.location(p.field), f"{format_path(p.field)}: {problem}")
            for p, problem in bad
            if p.field is not None
        ]
        if self.reach is not None and doc.complete("agents"):
            fields = {p.field for p, _ in bad}
            problems += _unreachable_tasks(doc, voxel_map, points, fields, self.reach)
        return problems

    def _note(self, doc: Document, where: FieldPath, why: str) -> None:
        self.notes.append(
            f"{doc.location(where).prefix()}: points not checked against the map: {why}"
        )

    def _load(self, spec: MapSpec, seeds: tuple[Vec3, ...], *, scan: bool) -> VoxelMap | None:
        from missionctl.maps.loading import cached_map_for, load_map

        # Risk and ceiling do not change the voxels.
        key = (replace(spec, risk=RiskParams(), ceiling_m=None), seeds)
        if key not in self._maps:
            if scan:
                found = (
                    cached_map_for(key[0], seeds, cache=self.cache)
                    if self.cache is not None
                    else None
                )
            else:
                found = load_map(key[0], cache=self.cache)
            self._maps[key] = found
        return self._maps[key]


def validate_with_map(
    paths: Sequence[Path],
    *,
    check_map: bool = True,
    cache: bool = True,
    library_checks: Sequence[LibraryCheck] = (),
    reach: Reachability | None = None,
) -> ValidationReport:
    """:func:`missionctl.spec.validate_paths`, plus every mission's points against its map.

    With ``check_map`` false it is ``validate_paths`` alone; with ``cache`` false the user's map
    cache is neither read nor written (a scan's points are then not checked). What could not be
    checked is in the report's ``notes``. ``library_checks`` go to ``validate_paths``. With
    ``reach``, a task walled off from every agent that can do it is refused too.
    """
    check = MapPointCheck(MapCache.default() if cache else None, reach=reach)
    report = validate_paths(
        paths, mission_checks=[check] if check_map else [], library_checks=library_checks
    )
    return replace(report, notes=(*report.notes, *check.notes))
