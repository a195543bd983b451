"""Gazebo SDF worlds: the meshes that a world places with poses, assembled in world coordinates.

A world lists models; each has a link with a mesh (``model://NAME/...`` URI) and poses. The
world's ``<state>`` block holds where every link actually is (the saved simulation state), so a
link's pose is read from there when present, else composed from the model and link poses.
SDF poses are ``x y z roll pitch yaw`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)``; Gazebo meshes are
Y-up, and the link poses (roll = pi/2) turn them to z up, so no extra axis swap is applied.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError

__all__ = ["MeshPlacement", "pose_matrix", "read_world", "world_triangles"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class MeshPlacement:
    """One mesh of a world: the file, its scale, and the 4x4 pose of its link in the world."""

    model: str
    mesh: Path
    scale: tuple[float, float, float]
    pose: FloatArray


def _numbers(text: str, count: int, what: str) -> list[float]:
    """The ``count`` numbers of an SDF element's text, or a MapError quoting it."""
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise MapError(f"{what} '{text.strip()[:80]}' must be {count} finite numbers")
    return values


def pose_matrix(text: str) -> FloatArray:
    """The 4x4 transform of an SDF ``<pose>`` text ``x y z roll pitch yaw``."""
    x, y, z, roll, pitch, yaw = _numbers(text, 6, "SDF pose x y z roll pitch yaw")
    cr, sr, cp, sp, cy, sy = (
        np.cos(roll),
        np.sin(roll),
        np.cos(pitch),
        np.sin(pitch),
        np.cos(yaw),
        np.sin(yaw),
    )
    m = np.eye(4)
    m[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    m[:3, 3] = (x, y, z)
    return m


def _model_dirs(world: Path) -> list[Path]:
    """Where ``model://`` URIs are looked up: GAZEBO_MODEL_PATH, then folders beside the world."""
    dirs = [Path(p) for p in os.environ.get("GAZEBO_MODEL_PATH", "").split(os.pathsep) if p]
    base = world.parent
    dirs += [base, base / "models", *sorted(p for p in base.glob("*/models") if p.is_dir())]
    return dirs


def _resolve(uri: str, world: Path, dirs: list[Path]) -> Path:
    if uri.startswith("model://"):
        rel = uri[len("model://") :]
        for d in dirs:
            if (d / rel).is_file():
                return d / rel
        # Gazebo names copies of a model NAME_1, NAME_2, ...; worlds saved from the editor can
        # point at such a copy that was never written to disk. Fall back to the original model.
        model, _, rest = rel.partition("/")
        base = re.sub(r"_\d+$", "", model)
        if base != model:
            alt = (
                f"{base}/{rest}".replace(Path(rest).stem, base)
                if Path(rest).stem == model
                else f"{base}/{rest}"
            )
            for d in dirs:
                if (d / alt).is_file():
                    return d / alt
        raise MapError(
            f"{world}: mesh '{uri}' not found in GAZEBO_MODEL_PATH or the folders beside the world "
            f"({', '.join(str(d) for d in dirs)})"
        )
    path = Path(uri[len("file://") :] if uri.startswith("file://") else uri)
    path = path if path.is_absolute() else world.parent / path
    if not path.is_file():
        raise MapError(f"{world}: mesh '{uri}' not found")
    return path


def read_world(path: Path) -> list[MeshPlacement]:
    """Every mesh a world places, with its world pose (see module docstring)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise MapError(f"{path}: cannot read SDF world: {exc}") from exc
    world = root.find("world")
    if world is None:
        raise MapError(f"{path}: no <world> element; is this an SDF world file?")
    try:
        placed = _placements(world)
    except MapError as exc:
        raise MapError(f"{path}: {exc}") from None
    dirs = _model_dirs(path)
    out = [
        MeshPlacement(name, _resolve(uri, path, dirs), scale, pose)
        for name, uri, scale, pose in placed
    ]
    if not out:
        raise MapError(f"{path}: the world places no meshes")
    return out


def _pose_of(element: ET.Element) -> FloatArray:
    pose = element.find("pose")
    return pose_matrix(pose.text) if pose is not None and pose.text else np.eye(4)


def _placements(
    world: ET.Element,
) -> list[tuple[str, str, tuple[float, float, float], FloatArray]]:
    """(model, mesh URI, scale, world pose) of every mesh link; errors name the model."""
    state_links: dict[tuple[str, str], FloatArray] = {}
    for model in world.findall("state/model"):
        for link in model.findall("link"):
            link_state = link.find("pose")
            if link_state is not None and link_state.text:
                key = (model.get("name", ""), link.get("name", ""))
                try:
                    state_links[key] = pose_matrix(link_state.text)
                except MapError as exc:
                    raise MapError(f"state of model '{key[0]}', link '{key[1]}': {exc}") from None
    out = []
    for model in world.findall("model"):
        name = model.get("name", "")
        try:
            m_pose = _pose_of(model)
            for link in model.findall("link"):
                mesh = link.find("collision/geometry/mesh")
                if mesh is None:
                    mesh = link.find("visual/geometry/mesh")
                if mesh is None:
                    continue  # planes, boxes: not part of the mine's surface
                uri = mesh.findtext("uri", "").strip()
                sx, sy, sz = _numbers(mesh.findtext("scale", "1 1 1"), 3, "mesh scale")
                pose = state_links.get((name, link.get("name", "")))
                if pose is None:
                    pose = m_pose @ _pose_of(link)
                out.append((name, uri, (sx, sy, sz), pose))
        except MapError as exc:
            raise MapError(f"model '{name}': {exc}") from None
    return out


def world_triangles(
    path: Path, report: Callable[[str, float], None] | None = None
) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """All triangles of a world in world coordinates: vertices (V, 3) and triangles (T, 3)."""
    from missionctl.maps.budget import MAX_TRIANGLES, check_count
    from missionctl.maps.headers import DECIMATE
    from missionctl.maps.surface import read_mesh

    placements = read_world(path)
    cache: dict[Path, tuple[FloatArray, npt.NDArray[np.int64]]] = {}
    vertices: list[FloatArray] = []
    triangles: list[npt.NDArray[np.int64]] = []
    count = 0
    for n, place in enumerate(placements):
        if place.mesh not in cache:
            cache[place.mesh] = read_mesh(place.mesh)
        v, t = cache[place.mesh]
        # Counted before the copy is made: a world may place one large mesh a thousand times.
        placed = sum(len(t) for t in triangles) + len(t)
        check_count(
            placed,
            MAX_TRIANGLES,
            subject=f"{path}: with model '{place.model}' ({place.mesh.name}) the world places",
            unit="triangles",
            fix=DECIMATE,
        )
        world_v = (v * np.array(place.scale)) @ place.pose[:3, :3].T + place.pose[:3, 3]
        vertices.append(world_v)
        triangles.append(t + count)
        count += len(v)
        if report is not None:
            report(f"reading {len(placements)} meshes of {path.name}", (n + 1) / len(placements))
    return np.concatenate(vertices), np.concatenate(triangles)
