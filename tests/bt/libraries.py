"""The reference library's YAML with one thing changed: a cycle, a diamond tower, a deep chain.

Each change hangs below 'Update path', so the task tree grows and the default tree does not.
"""

from __future__ import annotations

from tests.conftest import REFERENCE_LIBRARY

REFERENCE_TEXT = REFERENCE_LIBRARY.read_text()
_UPDATE_PATH = "  - name: Update path\n    post: [Has path]\n"
#: 'Arm' needs 'Is flying', which needs 'Is armed' through 'Takeoff'.
CYCLE_TEXT = REFERENCE_TEXT.replace(
    "  - name: Arm\n    post: [Is armed]\n",
    "  - name: Arm\n    pre: [Is flying]\n    post: [Is armed]\n",
)


def with_diamonds(levels: int) -> str:
    """'Update path' needs ``d{levels}``; each level needs the one below through a left and a
    right action, so the tree doubles at every level."""
    lines = [f"  - name: Update path\n    pre: [d{levels}]\n    post: [Has path]\n"]
    lines.append("  - {name: base, post: [d0]}\n")
    for i in range(1, levels + 1):
        lines.append(f"  - {{name: left {i}, pre: [d{i - 1}], post: [l{i}]}}\n")
        lines.append(f"  - {{name: right {i}, pre: [d{i - 1}], post: [r{i}]}}\n")
        lines.append(f"  - {{name: join {i}, pre: [l{i}, r{i}], post: [d{i}]}}\n")
    return REFERENCE_TEXT.replace(_UPDATE_PATH, "".join(lines))


def with_chain(length: int, *, name: str = "step", condition: str = "c") -> str:
    """'Update path' needs a chain of ``length`` conditions, two tree levels each."""
    last = f"{condition}{length - 1}"
    lines = [f"  - name: Update path\n    pre: [{last}]\n    post: [Has path]\n"]
    lines.append(f"  - {{name: {name} 0, post: [{condition}0]}}\n")
    lines += [
        f"  - {{name: {name} {i}, pre: [{condition}{i - 1}], post: [{condition}{i}]}}\n"
        for i in range(1, length)
    ]
    return REFERENCE_TEXT.replace(_UPDATE_PATH, "".join(lines))
