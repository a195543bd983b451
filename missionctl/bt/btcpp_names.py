"""The names BehaviorTree.CPP 4.x reserves, and the XML-safe IDs our leaves and trees get.

A leaf is written in BT.CPP's short form, ``<FollowPath name="Follow path"/>``: the element
name is the node's registered ID. So an ID must not be one that BT.CPP registers itself (an
action "Sleep" would bind the built-in SleepNode, a condition "Timeout" would become a
decorator), nor a tag of the format (``<Action name=.../>`` is the long form without its ID),
nor ``Root``, which 4.8.4 and later refuse as a node or tree ID. IDs use ASCII letters, digits
and ``_`` only: 4.10 refuses ``.``, ``:``, spaces and the like in model names.
"""

from __future__ import annotations

import re

__all__ = [
    "BUILTIN_NODE_IDS",
    "FORMAT_ELEMENTS",
    "ID_PATTERN",
    "RESERVED_IDS",
    "IdAllocator",
    "check_tree_id",
    "xml_id",
]

#: Every node ID that a ``BehaviorTreeFactory`` of some 4.x release registers on construction.
#: From ``src/bt_factory.cpp`` of BehaviorTree.CPP, union over the tags 4.0.1 to 4.10.0: the
#: 41 that 4.8.2 registers (as bundled in PyPI's behaviortreepy; ``tests/bt/test_btcpp_load.py``
#: probes its factory and checks this list against it), plus ``ManualSelector`` (4.0 only),
#: ``SequenceStar`` (4.x built with ``USE_BTCPP3_OLD_NAMES``) and ``TryCatch`` (4.10).
BUILTIN_NODE_IDS: tuple[str, ...] = (
    "AlwaysFailure",
    "AlwaysSuccess",
    "AsyncFallback",
    "AsyncSequence",
    "Delay",
    "Fallback",
    "ForceFailure",
    "ForceSuccess",
    "IfThenElse",
    "Inverter",
    "KeepRunningUntilFailure",
    "LoopBool",
    "LoopDouble",
    "LoopInt",
    "LoopString",
    "ManualSelector",
    "Parallel",
    "ParallelAll",
    "Precondition",
    "ReactiveFallback",
    "ReactiveSequence",
    "Repeat",
    "RetryUntilSuccessful",
    "RunOnce",
    "Script",
    "ScriptCondition",
    "Sequence",
    "SequenceStar",
    "SequenceWithMemory",
    "SetBlackboard",
    "SkipUnlessUpdated",
    "Sleep",
    "SubTree",
    "Switch2",
    "Switch3",
    "Switch4",
    "Switch5",
    "Switch6",
    "Timeout",
    "TryCatch",
    "UnsetBlackboard",
    "WaitValueUpdate",
    "WasEntryUpdated",
    "WhileDoElse",
)
#: Element names the format gives a meaning (``src/xml_parsing.cpp``): a leaf ID equal to one
#: would be read as that element.
FORMAT_ELEMENTS: tuple[str, ...] = (
    "Action",
    "BehaviorTree",
    "Condition",
    "Control",
    "Decorator",
    "SubTree",
    "TreeNodesModel",
    "include",
    "inout_port",
    "input_port",
    "output_port",
    "root",
)
#: IDs no leaf or tree may take: the built-ins, the format's elements, and ``Root`` (refused from
#: 4.8.4: "'Root' is a reserved name and cannot be used as a node type").
RESERVED_IDS: frozenset[str] = frozenset({*BUILTIN_NODE_IDS, *FORMAT_ELEMENTS, "Root"})
#: An ID every 4.x release accepts: an XML name without ``.``, ``-`` or ``:``.
ID_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def xml_id(name: str) -> str:
    """A valid XML name in CamelCase derived from ``name`` (ASCII letters and digits only).

    It may be reserved; :class:`IdAllocator` gives out the IDs a document uses.

    >>> xml_id("Set flight mode OFFBOARD")
    'SetFlightModeOffboard'
    >>> xml_id("2nd pass")
    'N2ndPass'
    """
    words = re.findall(r"[A-Za-z0-9]+", name)
    ident = "".join(w[:1].upper() + w[1:].lower() for w in words) or "Node"
    # An XML name cannot start with a digit; "xml" prefixes are reserved.
    if ident[0].isdigit() or ident.lower().startswith("xml"):
        ident = "N" + ident
    return ident


def check_tree_id(tree_id: str) -> None:
    """Raise ``ValueError`` unless ``tree_id`` can name a ``<BehaviorTree>`` in every 4.x."""
    if not ID_PATTERN.fullmatch(tree_id):
        raise ValueError(f"tree ID {tree_id!r} is not an ID of letters, digits and '_'")
    if tree_id in RESERVED_IDS:
        raise ValueError(f"tree ID {tree_id!r} is reserved by BehaviorTree.CPP")


class IdAllocator:
    """Gives each (kind, name) one ID, unique in the document and never reserved.

    The ID is :func:`xml_id` of the name. When that is reserved or taken, the kind is appended
    (an action "Sleep" is ``SleepAction``, a condition "root" ``RootCondition``), then a number
    (``SleepAction2``): deterministic for a given order of first use.
    """

    def __init__(self, taken: tuple[str, ...] = ()) -> None:
        self._ids: dict[tuple[str, str], str] = {}
        self._taken: set[str] = set(taken)

    def __call__(self, kind: str, name: str) -> str:
        """The ID of the leaf (or other named thing) ``kind`` ``name``, the same on every call."""
        key = (kind, name)
        if key not in self._ids:
            self._ids[key] = self.fresh(xml_id(name), kind)
        return self._ids[key]

    def fresh(self, ident: str, suffix: str = "") -> str:
        """A new ID: ``ident`` if free, else ``ident + suffix``, else that with a number."""
        if not self._free(ident):
            ident += suffix
        base, n = ident, 2
        while not self._free(ident):
            ident, n = f"{base}{n}", n + 1
        self._taken.add(ident)
        return ident

    def _free(self, ident: str) -> bool:
        return ident not in self._taken and ident not in RESERVED_IDS

    def models(self, kinds: tuple[str, ...] = ("Action", "Condition")) -> list[tuple[str, str]]:
        """(kind, ID) of every ID of ``kinds`` given out, kind by kind, in first-use order."""
        pairs = [(kind, ident) for (kind, _), ident in self._ids.items() if kind in kinds]
        return sorted(pairs, key=lambda p: kinds.index(p[0]))
