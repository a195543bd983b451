"""``--policy``: validated against, and documented from, the allocation policy registry."""

from __future__ import annotations

from typing import Annotated, Any

import typer
import typer.core


def policy_name(value: str | None) -> str | None:
    """``--policy``: a name in the allocation policy registry, the one list of policies.

    The registry is read only when the option is given, so ``missionctl --help`` does not import
    the allocation package, and a policy registered after import (a plugin, a test) is valid.
    """
    if value is None:
        return None
    from missionctl.allocation import policy_names

    if value not in policy_names():
        raise typer.BadParameter(f"{value!r} is not one of {', '.join(policy_names())}")
    return value


def complete_policy(incomplete: str) -> list[str]:
    from missionctl.allocation import policy_names

    return [name for name in policy_names() if name.startswith(incomplete)]


PolicyOverride = Annotated[
    str | None,
    typer.Option(
        metavar="NAME",
        callback=policy_name,
        autocompletion=complete_policy,
        help="Override auction.policy.",
    ),
]
"""``--policy`` of the commands that fly a mission (run, serve)."""


class PolicyCommand(typer.core.TyperCommand):
    """A command whose ``--policy`` help lists the registry's policies, read when help is shown."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._policy = next(p for p in self.params if p.name == "policy")
        self._policy_help = getattr(self._policy, "help", None) or ""

    def format_help(self, ctx: Any, formatter: Any) -> None:
        from missionctl.allocation import policy_summaries

        lines = "; ".join(f"{name}: {text}" for name, text in policy_summaries().items())
        self._policy.help = f"{self._policy_help} {lines}."  # type: ignore[attr-defined]
        super().format_help(ctx, formatter)
