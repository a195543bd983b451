"""Behaviour trees: the tree model, back-chaining synthesis, exporters, and the py_trees runtime.

Typical use::

    from missionctl.bt import synthesize, to_text
    from missionctl.spec import load_library

    result = synthesize(load_library("capability_libraries/px4_quadrotor.yaml"), "At goal point")
    print(to_text(result.tree))

The runtime names (:func:`build_behaviour`, :class:`TreeRunner`, :class:`ActionLeaf`,
:class:`ConditionLeaf`) are imported on first use, so that synthesis and export never import
py_trees.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from missionctl.bt.export_btcpp import to_btcpp, xml_id
from missionctl.bt.export_dot import dot_available, render, to_dot
from missionctl.bt.export_json import from_dict, to_dict, to_json
from missionctl.bt.export_text import to_text
from missionctl.bt.formats import EXTENSIONS, FORMATS, export, write_tree
from missionctl.bt.mission_trees import (
    HAS_TASK,
    IDLE_TIMEOUT_ELAPSED,
    MissionTrees,
    mission_trees,
    root_tree,
    write_mission_trees,
)
from missionctl.bt.primitives import Outcome, PrimitiveRegistry, UnboundPrimitive
from missionctl.bt.synthesis import SynthesisResult, goal_name, synthesize
from missionctl.bt.tree import Node, NodeType, walk

if TYPE_CHECKING:
    from missionctl.bt.runtime import ActionLeaf, ConditionLeaf, TreeRunner, build_behaviour

__all__ = [
    "EXTENSIONS",
    "FORMATS",
    "HAS_TASK",
    "IDLE_TIMEOUT_ELAPSED",
    "ActionLeaf",
    "ConditionLeaf",
    "MissionTrees",
    "Node",
    "NodeType",
    "Outcome",
    "PrimitiveRegistry",
    "SynthesisResult",
    "TreeRunner",
    "UnboundPrimitive",
    "build_behaviour",
    "dot_available",
    "export",
    "from_dict",
    "goal_name",
    "mission_trees",
    "render",
    "root_tree",
    "synthesize",
    "to_btcpp",
    "to_dict",
    "to_dot",
    "to_json",
    "to_text",
    "walk",
    "write_mission_trees",
    "write_tree",
    "xml_id",
]

_RUNTIME = frozenset({"ActionLeaf", "ConditionLeaf", "TreeRunner", "build_behaviour"})


def __getattr__(name: str) -> Any:
    # PEP 562: import py_trees only when the runtime is first asked for.
    if name in _RUNTIME:
        from missionctl.bt import runtime

        return getattr(runtime, name)
    raise AttributeError(f"module 'missionctl.bt' has no attribute {name!r}")
