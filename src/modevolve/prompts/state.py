"""The `PlanningState` of one decision step of a scenario, by simulating up to it."""

from __future__ import annotations

import contextlib

from modevolve.dispatch import GreedyDispatcher
from modevolve.errors import DataError
from modevolve.scenarios import Scenario
from modevolve.sim import simulate
from modevolve.sim.state import Plan, Planner, PlanningState, Semantics


class _Reached(Exception):
    """Raised by the recorder to stop the simulation once the wanted step is seen."""


class _Recorder:
    """Plans with `inner` and keeps the state of step `step` (then stops the run)."""

    def __init__(self, inner: Planner, step: int) -> None:
        self.name = f"record[{inner.name}]"
        self.inner = inner
        self.step = step
        self.seen: list[int] = []
        self.state: PlanningState | None = None

    def plan(self, state: PlanningState) -> Plan:
        self.seen.append(state.step)
        if state.step == self.step:
            self.state = state
            raise _Reached
        return self.inner.plan(state)


def state_at_step(
    scenario: Scenario,
    step: int,
    *,
    planner: Planner | None = None,
    semantics: Semantics = "paper",
    interval: int | None = None,
) -> PlanningState:
    """The state handed to the planner at decision step `step`, earlier steps planned by
    `planner` (the greedy dispatcher by default). Raise `DataError` for a step with no decision."""
    if planner is None:
        planner = GreedyDispatcher()
    if step < 0:
        raise DataError(f"step must be >= 0, got {step}")
    rec = _Recorder(planner, step)
    with contextlib.suppress(_Reached):
        simulate(scenario, rec, semantics=semantics, interval=interval)
    if rec.state is None:
        planned = ", ".join(map(str, rec.seen)) or "none"
        raise DataError(
            f"scenario {scenario.label}: no decision at step {step} "
            f"(steps with requests to plan: {planned})"
        )
    return rec.state
