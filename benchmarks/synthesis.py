"""Benchmark: back-chaining synthesis on a generated library of 500 actions and depth 50.

Goal: synthesis of the deepest goal under 50 ms. The reference, timed in the same run, is the
textbook recursive back-chainer without memoization (it recomputes the cost and the subtree of a
condition everywhere it is needed). Its time grows exponentially with depth, so it is timed on
the same library cut to increasing depths until one run exceeds a budget; the two are checked to
build the same tree wherever both run.

Run: ``python benchmarks/synthesis.py`` (fixed seed; prints a table).
"""

from __future__ import annotations

import random
import statistics
import time
from collections.abc import Callable

from missionctl.bt import Node, synthesize, to_dict
from missionctl.spec import Action, CapabilityLibrary

SEED = 20261214
ACTIONS = 500
DEPTH = 50
REPEATS = 20
NAIVE_BUDGET_S = 1.0


def generate(*, seed: int, actions: int = ACTIONS, depth: int = DEPTH) -> CapabilityLibrary:
    """``depth`` layers of ``actions // depth`` actions; layer L needs conditions of layer L-1.

    Action j of layer L achieves condition ``L.j`` (so every condition has an achiever) and,
    half the time, a second condition of its layer (so conditions have competing achievers);
    it needs 1 to 3 conditions of layer L-1. The goal is a condition of the last layer.
    """
    rng = random.Random(seed)
    width = actions // depth
    out: list[Action] = []
    for layer in range(depth):
        for j in range(width):
            post = [f"{layer}.{j}"]
            if rng.random() < 0.5:
                post.append(f"{layer}.{rng.randrange(width)}")
            pre = (
                rng.sample([f"{layer - 1}.{k}" for k in range(width)], rng.randint(1, 3))
                if layer
                else []
            )
            out.append(
                Action(
                    f"a{layer}.{j}",
                    tuple(pre),
                    tuple(dict.fromkeys(post)),
                    float(rng.randint(1, 9)),
                )
            )
    return CapabilityLibrary(f"generated-{actions}x{depth}", tuple(out))


def cut(library: CapabilityLibrary, depth: int) -> CapabilityLibrary:
    """The first ``depth`` layers of a generated library."""
    keep = tuple(a for a in library.actions if int(a.name[1:].split(".")[0]) < depth)
    return CapabilityLibrary(f"{library.name}[:{depth}]", keep)


def naive_synthesize(library: CapabilityLibrary, goal: str) -> Node:
    """The reference: recursive back-chaining, no memo; same choices (cost, then library order)."""
    index = {a.name: i for i, a in enumerate(library.actions)}

    def achievers(cond: str) -> list[Action]:
        return [a for a in library.actions if cond in a.post]

    def cost(cond: str) -> float:
        found = achievers(cond)
        if not found:
            return 0.0
        return min(a.cost + sum(cost(p) for p in a.pre) for a in found)

    def expand(cond: str) -> Node:
        found = achievers(cond)
        if not found:
            return Node.condition(cond)
        best = min(found, key=lambda a: (a.cost + sum(cost(p) for p in a.pre), index[a.name]))
        leaf = Node.action(best.name, best.primitive)
        body = Node.sequence(best.name, *map(expand, best.pre), leaf) if best.pre else leaf
        return Node.fallback(cond, Node.condition(cond), body)

    return expand(goal)


def tree_size(node: Node) -> int:
    """Nodes in the tree a DAG of shared subtrees denotes (counted once per occurrence)."""
    memo: dict[int, int] = {}
    # Post-order without recursion: children are counted before their parents.
    stack: list[tuple[Node, bool]] = [(node, False)]
    while stack:
        current, done = stack.pop()
        if id(current) in memo:
            continue
        if done:
            memo[id(current)] = 1 + sum(memo[id(c)] for c in current.children)
        else:
            stack.append((current, True))
            stack.extend((c, False) for c in current.children if id(c) not in memo)
    return memo[id(node)]


def timed(fn: Callable[[], object], repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        out.append((time.perf_counter() - start) * 1e3)
    return out


def main() -> None:
    library = generate(seed=SEED)
    goal = f"{DEPTH - 1}.0"
    print(f"library: {len(library.actions)} actions, depth {DEPTH}, seed {SEED}, goal '{goal}'")
    print()
    print(f"{'synthesis (memoized)':<34} {'median ms':>10} {'min ms':>8} {'max ms':>8}")
    for label, alternatives in (("cheapest achiever", False), ("--alternatives", True)):
        times = timed(
            lambda a=alternatives: synthesize(library, goal, alternatives=a, limit=False), REPEATS
        )
        print(
            f"{label:<34} {statistics.median(times):>10.2f} {min(times):>8.2f} {max(times):>8.2f}"
        )
    result = synthesize(library, goal, limit=False)
    print(f"expanded tree size: {tree_size(result.tree):.3e} nodes (shared in memory)")
    print()
    print(f"{'depth':>5} {'tree nodes':>11} {'memoized ms':>12} {'naive ms':>10} {'ratio':>8}")
    depth = 2
    while depth <= DEPTH:
        sub = cut(library, depth)
        sub_goal = f"{depth - 1}.0"
        memo_ms = min(timed(lambda s=sub, g=sub_goal: synthesize(s, g, limit=False), 5))
        start = time.perf_counter()
        naive = naive_synthesize(sub, sub_goal)
        naive_ms = (time.perf_counter() - start) * 1e3
        memo_tree = synthesize(sub, sub_goal, limit=False).tree
        assert to_dict(naive) == to_dict(memo_tree), f"trees differ at depth {depth}"
        print(
            f"{depth:>5} {tree_size(memo_tree):>11} {memo_ms:>12.3f} {naive_ms:>10.1f} "
            f"{naive_ms / memo_ms:>7.0f}x"
        )
        if naive_ms > NAIVE_BUDGET_S * 1e3:
            print(f"(naive reference stopped: one run exceeded {NAIVE_BUDGET_S:.0f} s)")
            break
        depth += 1


if __name__ == "__main__":
    main()
