"""The registry that binds a capability library's actions and conditions to vehicle primitives.

A behaviour tree is built offline from names. At run time every Action leaf looks up an
:data:`ActionFn` and every Condition leaf a :data:`ConditionFn` in a :class:`PrimitiveRegistry`,
keyed by the primitive name of the action or condition (by default its name in snake_case, see
:func:`missionctl.spec.primitive_name`). The dry-run simulator and PX4 fill the same registry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from missionctl.errors import UnboundPrimitive
from missionctl.outcome import Outcome
from missionctl.spec.schema import did_you_mean

__all__ = ["ActionFn", "ConditionFn", "HaltFn", "Outcome", "PrimitiveRegistry", "UnboundPrimitive"]


#: Called on every tick while the action runs. The first call starts it; it must not block.
ActionFn = Callable[[], Outcome]
#: Called when a running action is pre-empted (a higher-priority branch took over).
HaltFn = Callable[[], None]
#: Senses a condition; must be cheap and must not block.
ConditionFn = Callable[[], bool]


@dataclass
class PrimitiveRegistry:
    """Primitive name -> callable, for actions (with an optional halt) and conditions."""

    actions: dict[str, tuple[ActionFn, HaltFn | None]] = field(default_factory=dict)
    conditions: dict[str, ConditionFn] = field(default_factory=dict)

    def register_action(self, name: str, fn: ActionFn, halt: HaltFn | None = None) -> None:
        self.actions[name] = (fn, halt)

    def register_condition(self, name: str, fn: ConditionFn) -> None:
        self.conditions[name] = fn

    def action(self, name: str) -> tuple[ActionFn, HaltFn | None]:
        try:
            return self.actions[name]
        except KeyError:
            hint = did_you_mean(name, set(self.actions))
            raise UnboundPrimitive(f"no action primitive '{name}' is bound{hint}") from None

    def condition(self, name: str) -> ConditionFn:
        try:
            return self.conditions[name]
        except KeyError:
            hint = did_you_mean(name, set(self.conditions))
            raise UnboundPrimitive(f"no condition primitive '{name}' is bound{hint}") from None
