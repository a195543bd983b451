"""How big a synthesized tree may be, and the message that says why one is too big.

Synthesis shares a condition's subtree wherever it is needed, so the tree in memory stays linear
in the library, and the BehaviorTree.CPP export, the Graphviz drawing and the py_trees runtime
share it too. But the tree a library denotes can be exponentially larger: a "diamond" (a
condition needed by two actions that are both needed by a third, and so on) doubles at every
level, and the JSON and text exports, like BT.CPP when it loads SubTrees, write every place a
subtree occurs. A tree past :data:`MAX_TREE_NODES` is refused with the diamond that makes it big,
and one past :data:`MAX_TREE_LEVELS` with its chain: py_trees ticks by recursion.
"""

from __future__ import annotations

from missionctl.bt.tree import Interned, Node
from missionctl.errors import TreeTooLarge

__all__ = ["MAX_TREE_LEVELS", "MAX_TREE_NODES", "check_tree"]

#: Nodes of a tree as it runs, a shared subtree counted at every place it occurs (the reference
#: library's trees have 13 to 31). The JSON export writes about 1 KB per node at the depths
#: diamonds reach, so 10,000 nodes is about 10 MB per tree.
MAX_TREE_NODES = 10_000
#: Levels of a tree (a chain of N preconditions is 2N + 2 levels): py_trees ticks one Python
#: frame or two per level, within the interpreter's recursion limit of 1,000.
MAX_TREE_LEVELS = 300


def check_tree(tree: Node, what: str) -> None:
    """Raise :class:`TreeTooLarge` if ``tree`` passes either limit; ``what`` starts the message
    (``"lib.yaml: the tree for goal 'X'"``)."""
    interned = Interned([tree])
    top = interned.number(tree)
    levels = interned.levels()
    if levels[top] > MAX_TREE_LEVELS:
        raise TreeTooLarge(
            f"{what} is {levels[top]:,} levels deep (limit {MAX_TREE_LEVELS}): "
            f"{_chain(interned, top, levels)}"
        )
    sizes = interned.sizes()
    if sizes[top] > MAX_TREE_NODES:
        raise TreeTooLarge(
            f"{what} would have {sizes[top]:,} nodes (limit {MAX_TREE_NODES:,}): "
            f"{_diamond(interned, tree, sizes)}"
        )


def _diamond(interned: Interned, tree: Node, sizes: list[int]) -> str:
    """The shared subtree that repeats the most nodes, and two of the places that need it."""
    count = interned.occurrences(tree)
    shared = [n for n, kids in enumerate(interned.children) if kids and count[n] > 1]
    if not shared:
        return "no subtree is shared; the goal reaches too many actions for one tree"
    worst = max(shared, key=lambda n: ((count[n] - 1) * sizes[n], -n))
    parents = [p for p, kids in enumerate(interned.children) if worst in kids]
    # The two places that meet in the diamond, nearest the goal first.
    names = list(dict.fromkeys(interned.order[p].name for p in reversed(parents)))[:2]
    via = " and ".join(f"'{name}'" for name in names)
    if len(names) == 1:
        via = f"{via}, several times over"
    return (
        f"'{interned.order[worst].name}' (a subtree of {sizes[worst]:,} nodes) is needed in "
        f"{count[worst]:,} places, through {via}"
    )


def _chain(interned: Interned, top: int, levels: list[int]) -> str:
    """The conditions along the deepest path, the first few and the last."""
    names: list[str] = []
    node = top
    while True:
        current = interned.order[node]
        if current.type == "Fallback":
            names.append(f"'{current.name}'")
        kids = interned.children[node]
        if not kids:
            break
        node = max(kids, key=lambda k: levels[k])
    shown = [*names[:3], "...", names[-1]] if len(names) > 4 else names
    return f"a chain of {len(names):,} conditions, {' <- '.join(shown)}"
