"""Every start and task point of a mission against its map, one located line per bad point.

``validate`` (on the parts of a document that passed the schema), ``plan`` (as warnings) and
``run`` (as an error, before anything flies) print the same line for the same point::

    mission.yaml:23:18: tasks[2].location_m: (9.00, 4.00, 2.00) is inside rock, 1.2 m from ...

The cause comes from :mod:`missionctl.maps.diagnosis`; the ``FILE:LINE:COLUMN`` from the mission
file's marks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from missionctl.errors import Location, MapError
from missionctl.maps.diagnosis import PointProblem, diagnose_points
from missionctl.maps.voxelmap import VoxelMap
from missionctl.spec.loader import ValidationReport, locate_fields, validate_paths
from missionctl.spec.mission import VOXEL_SUFFIXES, build_map_spec, is_file, resolve
from missionctl.spec.model import MapSpec, Mission, Task, Vec3
from missionctl.spec.yamlio import Document, FieldPath, format_path

__all__ = [
    "MapPointCheck",
    "NamedPoint",
    "bad_points",
    "located_lines",
    "mission_points",
    "point_lines",
    "validate_with_map",
]


@dataclass(frozen=True)
class NamedPoint:
    """A point a mission uses: whose it is (``label``, "task 'T3'") and where it is written
    (``field``, ``("tasks", 3, "location_m")``; None for a task added during the run)."""

    point_m: Vec3
    label: str
    field: FieldPath | None = None


def mission_points(mission: Mission, added: Sequence[Task] = ()) -> list[NamedPoint]:
    """Every agent's start and every task's location, then the tasks ``added`` during the run."""
    points = [
        NamedPoint(a.start_m, f"agent '{a.name}'", ("agents", i, "start_m"))
        for i, a in enumerate(mission.agents)
    ]
    points += [
        NamedPoint(t.location_m, f"task '{t.id}'", ("tasks", i, "location_m"))
        for i, t in enumerate(mission.tasks)
    ]
    points += [NamedPoint(t.location_m, f"added task '{t.id}'") for t in added]
    return points


def _document_points(doc: Document) -> list[NamedPoint]:
    """The starts and task locations of the parts of a mission document that passed the schema."""
    points: list[NamedPoint] = []
    for section, key in (("agents", "start_m"), ("tasks", "location_m")):
        for i, item in doc.items(section):
            x, y, z = (float(v) for v in item[key])
            points.append(NamedPoint((x, y, z), "", (section, i, key)))
    return points


def bad_points(
    voxel_map: VoxelMap, points: Sequence[NamedPoint]
) -> list[tuple[NamedPoint, PointProblem]]:
    """Each point that cannot be used, with why (:func:`diagnose_points`), in order."""
    problems = diagnose_points(voxel_map, [p.point_m for p in points])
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

    Maps are loaded once per run, however many missions share one (the three cave scenarios
    share a generator). A map that can only be had by voxelizing a mesh is not built: that takes
    minutes, so the mission is noted as not checked.
    """

    notes: list[str] = field(default_factory=list)
    _maps: dict[MapSpec, VoxelMap] = field(default_factory=dict, repr=False)

    def __call__(self, doc: Document) -> list[tuple[Location, str]]:
        m = doc.section("map")
        if not isinstance(m, dict) or ("file" in m) == ("generator" in m):
            return []  # failed the schema, or already reported by check_mission
        where: FieldPath = ("map", "file") if "file" in m else ("map", "generator")
        if "file" in m:
            target = resolve(doc, m["file"])
            if not is_file(target):
                return []  # reported by check_mission
            if target.suffix.lower() not in VOXEL_SUFFIXES:
                self.notes.append(
                    f"{doc.location(where).prefix()}: points not checked: map.file "
                    f"'{m['file']}' is a mesh or point cloud, which validate does not voxelize"
                )
                return []
        spec = build_map_spec(doc)
        try:
            voxel_map = self._load(spec)
        except MapError as exc:
            return [(doc.location(where), f"{format_path(where)}: {exc}")]
        points = _document_points(doc)
        problems = diagnose_points(voxel_map, [p.point_m for p in points])
        return [
            (doc.location(p.field), f"{format_path(p.field)}: {problem}")
            for p, problem in zip(points, problems, strict=True)
            if problem is not None and p.field is not None
        ]

    def _load(self, spec: MapSpec) -> VoxelMap:
        from missionctl.maps.loading import load_map

        key = MapSpec(file=spec.file, generator=spec.generator, resolution_m=spec.resolution_m)
        if key not in self._maps:
            self._maps[key] = load_map(key)
        return self._maps[key]


def validate_with_map(paths: Sequence[Path], *, check_map: bool = True) -> ValidationReport:
    """:func:`missionctl.spec.validate_paths`, plus every mission's points against its map.

    With ``check_map`` false it is ``validate_paths`` alone. What could not be checked is in the
    report's ``notes``.
    """
    check = MapPointCheck()
    report = validate_paths(paths, mission_checks=[check] if check_map else [])
    return replace(report, notes=(*report.notes, *check.notes))
