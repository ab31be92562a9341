"""A repositioning planner: any method's planner for the passengers, then a rebalancing policy
for the taxis left idle. The loop calls it at every decision step (`plans_every_step`); at a step
with no passenger to plan only the policy runs, so the inner planner is called exactly when it
would be without repositioning."""

from __future__ import annotations

import time as _time
from collections.abc import Collection
from pathlib import Path
from typing import Protocol

from modevolve.errors import ModevolveError
from modevolve.registry import PlannerRequest
from modevolve.reposition.forecast import DemandForecast, forecast_for
from modevolve.reposition.objective import ObjectiveRebalancing, parse_reposition
from modevolve.reposition.policy import POLICIES, Rebalancing, get_policy
from modevolve.sim.state import Plan, Planner, PlanningState


class RepositionPolicy(Protocol):
    """What moves idle taxis: `Rebalancing`, `ObjectiveRebalancing`, or one that picks its
    objective at the first step (`evolve`)."""

    @property
    def name(self) -> str: ...

    def moves(
        self, state: PlanningState, forecast: DemandForecast, routed: Collection[int]
    ) -> dict[int, int]: ...


class RepositioningPlanner:
    """`inner` plans the passengers; `policy` moves the idle taxis it left unrouted, towards
    `forecast`'s demand; its name is the inner one's + the policy's. Each step's stats gain
    `n_moves` and `reposition_wall_s`."""

    plans_every_step = True

    def __init__(
        self,
        inner: Planner,
        policy: RepositionPolicy,
        forecast: DemandForecast,
    ) -> None:
        self.inner, self.policy, self.forecast = inner, policy, forecast
        self.name = f"{inner.name}+reposition-{policy.name}"

    def plan(self, state: PlanningState) -> Plan:
        plan = self.inner.plan(state) if state.requests else Plan({})
        t0 = _time.perf_counter()
        routed = {vid for vid, route in plan.routes.items() if route}
        moves = self.policy.moves(state, self.forecast, routed)
        stats = {
            **dict(plan.stats),
            "n_moves": len(moves),
            "reposition_wall_s": _time.perf_counter() - t0,
        }
        return Plan(plan.routes, stats, moves)


def repositioning_planner(planner: Planner, request: PlannerRequest) -> Planner:
    """`planner` with the repositioning `request.reposition` (the registry's seam; `none` is
    handled there and never gets here): a policy name, or a file holding a repositioning
    objective (`reposition.objective`). The forecast is built from the scenario."""
    policy = policy_for(request.reposition)
    if request.scenario is None:
        raise ModevolveError(f"--reposition {request.reposition} needs the scenario: pass it")
    return RepositioningPlanner(planner, policy, forecast_for(request.scenario))


def policy_for(spec: str) -> Rebalancing | ObjectiveRebalancing:
    """The policy `spec` names (`lp`, `lookahead`), or the repositioning objective in the file
    `spec` (refused code raises its verdict as an ObjectiveCodeError)."""
    if spec in POLICIES:
        return get_policy(spec)
    path = Path(spec)
    if not path.is_file():
        return get_policy(spec)  # the error naming the policies
    program = parse_reposition(path.read_text(encoding="utf-8", errors="replace"))
    return ObjectiveRebalancing(program, name="code")
