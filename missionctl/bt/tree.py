"""The behaviour-tree model: an immutable tree of Fallback, Sequence, Condition and Action nodes.

Trees are built offline (by :mod:`missionctl.bt.synthesis`) from names only. Exporters turn them
into JSON, text, Graphviz and BehaviorTree.CPP XML; :mod:`missionctl.bt.runtime` binds them to
vehicle primitives. Synthesis shares the subtree of a condition wherever it is needed, so a
:class:`Node` graph in memory may be a DAG; every consumer walks it as the tree it denotes.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

from missionctl.spec.model import primitive_name

if TYPE_CHECKING:
    from missionctl.spec.model import CapabilityLibrary

__all__ = ["COMPOSITES", "LEAVES", "Interned", "Node", "NodeType", "library_primitive", "walk"]

NodeType = Literal["Fallback", "Sequence", "Condition", "Action"]
#: Types that have children.
COMPOSITES: frozenset[str] = frozenset({"Fallback", "Sequence"})
#: Types that bind to a vehicle primitive.
LEAVES: frozenset[str] = frozenset({"Condition", "Action"})
_TYPES: frozenset[str] = frozenset(get_args(NodeType))


@dataclass(frozen=True, slots=True)
class Node:
    """One node of a behaviour tree.

    Parameters
    ----------
    type
        ``"Fallback"`` (ticks children in order until one does not fail), ``"Sequence"`` (ticks
        children in order until one does not succeed), ``"Condition"`` or ``"Action"``.
    name
        The condition or action name for leaves; free text for composites.
    children
        Children of a composite, in priority order; empty for leaves.
    primitive
        For leaves, the vehicle-primitive key (defaults to the snake_case of ``name``); empty for
        composites.

    Examples
    --------
    >>> Node.fallback("Is armed", Node.condition("Is armed"), Node.action("Arm")).children[1]
    Node(type='Action', name='Arm', children=(), primitive='arm')
    """

    type: NodeType
    name: str
    children: tuple[Node, ...] = ()
    primitive: str = ""

    def __post_init__(self) -> None:
        if self.type not in _TYPES:
            raise ValueError(f"unknown node type {self.type!r}")
        if self.type in COMPOSITES:
            if not self.children:
                raise ValueError(f"{self.type} '{self.name}' needs at least one child")
            if self.primitive:
                raise ValueError(f"{self.type} '{self.name}' cannot have a primitive")
        else:
            if self.children:
                raise ValueError(f"{self.type} '{self.name}' is a leaf and cannot have children")
            if not self.primitive:
                object.__setattr__(self, "primitive", primitive_name(self.name))

    @classmethod
    def fallback(cls, name: str, *children: Node) -> Node:
        return cls("Fallback", name, tuple(children))

    @classmethod
    def sequence(cls, name: str, *children: Node) -> Node:
        return cls("Sequence", name, tuple(children))

    @classmethod
    def condition(cls, name: str, primitive: str = "") -> Node:
        return cls("Condition", name, (), primitive)

    @classmethod
    def action(cls, name: str, primitive: str = "") -> Node:
        return cls("Action", name, (), primitive)

    @property
    def is_leaf(self) -> bool:
        return self.type in LEAVES


def walk(node: Node) -> Iterator[tuple[int, Node]]:
    """Every node of the tree in pre-order, with its depth (the root has depth 0).

    Iterative, so that deep trees do not hit Python's recursion limit.
    """
    stack: list[tuple[int, Node]] = [(0, node)]
    while stack:
        depth, current = stack.pop()
        yield depth, current
        stack.extend((depth + 1, child) for child in reversed(current.children))


def library_primitive(kind: str, name: str, library: CapabilityLibrary, default: str = "") -> str:
    """The primitive ``library`` binds a leaf to (runtime binding and JSON import share it).

    A condition's declared primitive, an action's ``primitive``, or ``default`` for an action
    the library does not have.
    """
    if kind == "Condition":
        return library.condition_primitive(name)
    return next((a.primitive for a in library.actions if a.name == name), default)


class Interned:
    """The distinct subtrees of some trees, each numbered once, equal structure = one number.

    Synthesis shares a condition's subtree by identity, and separate synthesis runs (task and
    default trees) build equal subtrees as separate objects; both become one entry here. The
    work is linear in the number of distinct nodes in memory, never in the size of the trees
    they denote (hashing a ``Node`` would walk the whole expanded tree).

    ``order[n]`` is a node of number ``n``, and numbers go children before parents;
    ``children[n]`` are the numbers of its children; ``number(node)`` gives the number of any
    node reachable from the roots.
    """

    def __init__(self, roots: Iterable[Node]) -> None:
        self._number: dict[int, int] = {}
        self._keep: list[Node] = []  # holds the nodes whose id() is a key, so ids are not reused
        keys: dict[tuple[str, str, str, tuple[int, ...]], int] = {}
        self.order: list[Node] = []
        self.children: list[tuple[int, ...]] = []
        stack: list[tuple[Node, bool]] = [(root, False) for root in roots]
        while stack:
            node, expanded = stack.pop()
            if id(node) in self._number:
                continue
            if node.children and not expanded:
                stack.append((node, True))
                stack.extend((c, False) for c in node.children if id(c) not in self._number)
                continue
            key = (
                node.type,
                node.name,
                node.primitive,
                tuple(self.number(c) for c in node.children),
            )
            if key not in keys:
                keys[key] = len(keys)
                self.order.append(node)
                self.children.append(key[3])
            self._number[id(node)] = keys[key]
            self._keep.append(node)

    def number(self, node: Node) -> int:
        """The number of ``node``'s structure (``KeyError`` for a node not under the roots)."""
        return self._number[id(node)]

    def sizes(self) -> list[int]:
        """Nodes in the tree each number denotes, shared subtrees counted at every place."""
        size: list[int] = []
        for kids in self.children:
            size.append(1 + sum(size[k] for k in kids))
        return size

    def levels(self) -> list[int]:
        """Levels of the tree each number denotes (a leaf is 1)."""
        level: list[int] = []
        for kids in self.children:
            level.append(1 + max((level[k] for k in kids), default=0))
        return level

    def occurrences(self, root: Node) -> list[int]:
        """How many times each number occurs in the tree ``root`` denotes (0: not under it)."""
        count = [0] * len(self.children)
        count[self.number(root)] = 1
        for n in range(len(self.children) - 1, -1, -1):  # parents before their children
            for k in self.children[n]:
                count[k] += count[n]
        return count

    def shared(self, count: list[int]) -> set[int]:
        """The composites that occur in more places than any of their parents (``count`` from
        :meth:`occurrences`): the subtrees to write, draw and run once.

        Within a shared subtree, a node that occurs once per occurrence of its parent is not
        itself shared, so each distinct subtree is a unit once, at its top.
        """
        most = [0] * len(self.children)
        for n, kids in enumerate(self.children):
            if count[n]:
                for k in kids:
                    most[k] = max(most[k], count[n])
        return {n for n, kids in enumerate(self.children) if kids and count[n] > max(most[n], 1)}
