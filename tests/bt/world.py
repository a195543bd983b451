"""A small in-test world: conditions are a set of names, actions take a few ticks each.

A ticked action checks that its preconditions hold when it starts, then completes after its
duration in ticks and makes its postconditions true. Halts are recorded. Nothing here knows the
tree: the world only sees primitive calls, as a vehicle backend would.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from missionctl.bt import Outcome, PrimitiveRegistry
from missionctl.bt.primitives import ActionFn, ConditionFn, HaltFn
from missionctl.spec import Action, CapabilityLibrary


@dataclass
class World:
    library: CapabilityLibrary
    true: set[str] = field(default_factory=set)
    durations: dict[str, int] = field(default_factory=dict)
    started: list[str] = field(default_factory=list)
    halted: list[str] = field(default_factory=list)
    violations: list[str] = field(default_factory=list)
    progress: dict[str, int] = field(default_factory=dict)

    def conditions(self) -> set[str]:
        lib = self.library
        names = {d.name for d in lib.conditions}
        names |= {c for a in lib.actions for c in (*a.pre, *a.post)}
        names |= {c for goal in lib.task_goals.values() for c in goal} | set(lib.default_goal)
        return names

    def registry(self, extra: tuple[str, ...] = ()) -> PrimitiveRegistry:
        """Every action and condition of the library bound to this world.

        ``extra`` adds conditions outside the library (``Has task``...), read from ``self.true``.
        """
        registry = PrimitiveRegistry()
        for action in self.library.actions:
            registry.register_action(action.primitive, self._act_fn(action), self._halt_fn(action))
        for name in self.conditions() | set(extra):
            registry.register_condition(self.library.condition_primitive(name), self._sense(name))
        return registry

    def _sense(self, name: str) -> ConditionFn:
        return lambda: name in self.true

    def _act_fn(self, action: Action) -> ActionFn:
        def act() -> Outcome:
            if action.name not in self.progress:
                self.started.append(action.name)
                missing = [p for p in action.pre if p not in self.true]
                if missing:
                    self.violations.append(f"{action.name} started without {missing}")
                self.progress[action.name] = 0
            self.progress[action.name] += 1
            if self.progress[action.name] >= self.durations.get(action.name, 1):
                del self.progress[action.name]
                self.true.update(action.post)
                return Outcome.SUCCESS
            return Outcome.RUNNING

        return act

    def _halt_fn(self, action: Action) -> HaltFn:
        def halt() -> None:
            self.halted.append(action.name)
            self.progress.pop(action.name, None)

        return halt
