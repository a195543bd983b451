"""The trees an agent runs in a mission: task tree, default tree, and the root that switches.

The root tree, as in the reference system::

    ? Root
    ├── → Run task
    │   ├── (Has task)               primitive has_task
    │   └── <task tree>
    └── → Default behaviour
        ├── (Idle timeout elapsed)   primitive idle_timeout_elapsed
        └── <default tree>

The agent provides both conditions in its :class:`~missionctl.bt.primitives.PrimitiveRegistry`.
While a task is assigned the task tree runs; when none is, and the idle timeout has elapsed, the
default tree (return home and land) runs. Otherwise the root fails: there is nothing to do and
the vehicle holds. Both composites are memoryless at run time, so assigning a task pre-empts the
default tree on the next tick (and halts its running action), and vice versa.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, NamedTuple

from missionctl.bt.export_btcpp import xml_id
from missionctl.bt.export_dot import dot_available
from missionctl.bt.formats import EXTENSIONS, make_folder, write_text, write_tree
from missionctl.bt.synthesis import synthesize
from missionctl.bt.tree import Node
from missionctl.files import check_outputs
from missionctl.spec.model import CapabilityLibrary, Mission

__all__ = [
    "DEFAULT_TREE_ID",
    "HAS_TASK",
    "IDLE_TIMEOUT_ELAPSED",
    "ROOT_TREE_ID",
    "MissionTrees",
    "mission_trees",
    "root_tree",
    "task_tree_id",
    "write_mission_trees",
]

#: Condition (primitive ``has_task``): a task is assigned to this agent.
HAS_TASK = "Has task"
#: Condition (primitive ``idle_timeout_elapsed``): no task for the mission's idle timeout.
IDLE_TIMEOUT_ELAPSED = "Idle timeout elapsed"
#: BehaviorTree.CPP ID (and DOT title) of the root tree; ``Root`` is reserved from BT.CPP 4.8.4.
ROOT_TREE_ID = "MainTree"
#: BehaviorTree.CPP ID (and DOT title) of the default tree.
DEFAULT_TREE_ID = "DefaultBehaviour"


def task_tree_id(task_type: str) -> str:
    """BehaviorTree.CPP ID (and DOT title) of the task tree of ``task_type``: ``InspectTask``."""
    return xml_id(f"{task_type} task")


class MissionTrees(NamedTuple):
    """The three trees of one agent and task type."""

    task: Node
    default: Node
    root: Node


def root_tree(task_tree: Node, default_tree: Node) -> Node:
    """The root: ``task_tree`` while a task is assigned, ``default_tree`` once idle long enough."""
    return Node.fallback(
        "Root",
        Node.sequence("Run task", Node.condition(HAS_TASK), task_tree),
        Node.sequence("Default behaviour", Node.condition(IDLE_TIMEOUT_ELAPSED), default_tree),
    )


def mission_trees(
    library: CapabilityLibrary, task_type: str = "inspect", *, alternatives: bool = False
) -> MissionTrees:
    """The task tree for ``task_type``, the default tree and the root tree of ``library``.

    Raises the errors of :func:`~missionctl.bt.synthesis.synthesize`.
    """
    task = synthesize(library, library.goal_for_task_type(task_type), alternatives=alternatives)
    default = synthesize(library, library.default_goal, alternatives=alternatives)
    return MissionTrees(task.tree, default.tree, root_tree(task.tree, default.tree))


def _safe(name: str) -> str:
    """A file or folder name from a name: other characters become '_', and one of dots only
    (the schema refuses '.' and '..' as names, but a Mission may be built in code) gets a '_'
    in front, so that nothing is written outside the output folder."""
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)
    return f"_{safe}" if not safe.strip(".") else safe


def _task_types(mission: Mission) -> list[str]:
    return list(dict.fromkeys(t.type for t in mission.tasks)) or ["inspect"]


class _Planned(NamedTuple):
    """One tree to write: where (relative to the output folder), under which ID, and its data."""

    stem: Path
    tree_id: str
    node: Node
    goal: tuple[str, ...] | None
    unexpanded: tuple[str, ...]
    subtrees: dict[str, Node] | None = None


def _agent_trees(
    library: CapabilityLibrary, folder: Path, task_types: list[str], *, alternatives: bool
) -> list[_Planned]:
    """The task, root and default trees of one agent, synthesized (nothing written yet)."""
    planned: list[_Planned] = []
    # The default tree does not depend on the task type: synthesized once per agent.
    default = synthesize(library, library.default_goal, alternatives=alternatives)
    for task_type in task_types:
        task = synthesize(library, library.goal_for_task_type(task_type), alternatives=alternatives)
        kind, task_id = _safe(task_type), task_tree_id(task_type)
        planned.append(
            _Planned(folder / f"task_{kind}", task_id, task.tree, task.goal, task.unexpanded)
        )
        sensed = (HAS_TASK, *task.unexpanded, IDLE_TIMEOUT_ELAPSED, *default.unexpanded)
        planned.append(
            _Planned(
                folder / f"root_{kind}",
                ROOT_TREE_ID,
                root_tree(task.tree, default.tree),
                None,
                tuple(dict.fromkeys(sensed)),
                {task_id: task.tree, DEFAULT_TREE_ID: default.tree},
            )
        )
    planned.append(
        _Planned(
            folder / "default", DEFAULT_TREE_ID, default.tree, default.goal, default.unexpanded
        )
    )
    return planned


def write_mission_trees(
    mission: Mission, out_dir: Path, *, alternatives: bool = False, renders: bool | None = None
) -> dict[str, Any]:
    """Write every agent's trees in every format under ``out_dir``; return the summary.

    Layout: ``<agent>/task_<type>.*``, ``<agent>/default.*`` and ``<agent>/root_<type>.*`` with
    extensions ``txt``, ``json``, ``dot``, ``xml`` (BehaviorTree.CPP) and, when ``renders`` (by
    default: when Graphviz ``dot`` is on the PATH), ``svg`` and ``png``. One root tree is written
    per task type of the mission's tasks (``inspect`` when there are none). The summary, also
    written to ``summary.json``, lists each tree's goal (``null`` for a root), its unexpanded
    (sensed) conditions, its BehaviorTree.CPP ``tree_id`` (the main tree of its ``.xml``, the
    title of its ``.dot``), and its files relative to ``out_dir``.

    Every tree is synthesized, and every file to write checked against the files the mission
    was read from (:class:`~missionctl.errors.OutputPathError`), before anything is written.
    """
    if renders is None:
        renders = dot_available()
    task_types = _task_types(mission)
    plans = [
        (
            agent,
            _agent_trees(
                agent.library, Path(_safe(agent.name)), task_types, alternatives=alternatives
            ),
        )
        for agent in mission.agents
    ]
    suffixes = [*EXTENSIONS.values(), *(("svg", "png") if renders else ())]
    outputs = {"summary": out_dir / "summary.json"}
    for _, planned in plans:
        for tree in planned:
            for suffix in suffixes:
                path = out_dir / tree.stem.parent / f"{tree.stem.name}.{suffix}"
                outputs[f"the output {path}"] = path
    check_outputs(outputs, mission.input_files())
    make_folder(out_dir)
    # Agents of one platform have identical trees: each distinct drawing goes through dot once.
    rendered: dict[tuple[str, str], Path] = {}
    agents: list[dict[str, Any]] = []
    for agent, planned in plans:
        trees = []
        for tree in planned:
            files = write_tree(
                tree.node,
                out_dir / tree.stem,
                tree_id=tree.tree_id,
                subtrees=tree.subtrees,
                renders=renders,
                rendered=rendered,
            )
            trees.append(
                {
                    "tree": tree.stem.name,
                    "tree_id": tree.tree_id,
                    "goal": None if tree.goal is None else list(tree.goal),
                    "unexpanded": list(tree.unexpanded),
                    "files": [f.relative_to(out_dir).as_posix() for f in files],
                }
            )
        agents.append({"agent": agent.name, "library": agent.library.name, "trees": trees})
    summary: dict[str, Any] = {"mission": mission.name, "agents": agents}
    write_text(out_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    return summary
