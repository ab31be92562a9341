"""The rebalancing policies (`--reposition lp|lookahead`): per zone a target of idle taxis from
the forecast, then the transportation problem (`reposition.lp`) moves the surplus.

Target: over the window of `window_s` from the first request time not yet visible (online:
t + 1; paper: t + the interval), a zone expects N ~ Poisson(d) requests (`forecast`); the k-th
taxi standing there serves one with probability P(N >= k). The fleet's counted supply is
handed out unit by unit to the highest such probabilities, down to `threshold`, so targets track
demand and never exceed the supply. The defaults (a 300 s window, threshold 0.3) were chosen on
generated seeds 100-103 of the S2/S6/S9 shapes, not on the seeds the README's table reports.

Supply: `lp` (the classic LP) counts idle taxis (movable) and taxis already driving to a zone
(fixed, at their target). `lookahead` also counts, as fixed supply at their drop-off zone, busy
taxis that become free within the window, so it moves fewer taxis where drop-offs will refill a
zone anyway.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass

import numpy as np

from modevolve.errors import ModevolveError
from modevolve.reposition.forecast import DemandForecast
from modevolve.reposition.lp import Transport, rebalance
from modevolve.sim.state import PlanningState

#: The default forecast window (s) and target threshold (`docs/repositioning.md`).
WINDOW_S = 300
THRESHOLD = 0.3


@dataclass(frozen=True, slots=True)
class Supply:
    """Taxis per zone index: `movable` idle ones (their ids by zone) and `fixed` ones that will be
    there (driving to it; `lookahead`: freed there within the window)."""

    movable: tuple[tuple[int, ...], ...]
    fixed: np.ndarray

    @property
    def total(self) -> int:
        return int(sum(len(m) for m in self.movable) + self.fixed.sum())


@dataclass(frozen=True, slots=True)
class Balance:
    """One step's rebalancing data by zone index: the `supply`, the forecast `demand`, the
    targets `goal`, the counted taxis `have`, the movable `surplus` and the `deficit`."""

    supply: Supply
    demand: np.ndarray
    goal: np.ndarray
    have: np.ndarray
    surplus: np.ndarray
    deficit: np.ndarray


@dataclass(frozen=True, slots=True)
class Rebalancing:
    """A rebalancing policy: the forecast `window_s`, the target `threshold`, and whether busy
    taxis freed within the window count as supply (`lookahead`)."""

    name: str
    lookahead: bool = False
    window_s: int = WINDOW_S
    threshold: float = THRESHOLD

    def supply(self, state: PlanningState, routed: Collection[int]) -> Supply:
        idx = state.city.index
        movable: list[list[int]] = [[] for _ in range(state.city.n_zones)]
        fixed = np.zeros(state.city.n_zones, dtype=np.int64)
        end = state.time + self.window_s
        for v in state.vehicles:
            if v.id in routed:
                continue
            if v.idle_at(state.time):
                movable[idx[v.zone]].append(v.id)
            elif not v.busy or (self.lookahead and v.available < end):
                fixed[idx[v.zone]] += 1
        return Supply(tuple(tuple(m) for m in movable), fixed)

    def targets(self, demand: np.ndarray, units: int) -> np.ndarray:
        """Whole targets per zone: `units` handed to the largest P(Poisson(demand) >= k)."""
        heap = [(-_tail(d, 1), z, 1) for z, d in enumerate(demand) if d > 0]
        heapq.heapify(heap)
        out = np.zeros(len(demand), dtype=np.int64)
        while heap and units > 0:
            p, z, k = heapq.heappop(heap)
            if -p < self.threshold:
                break
            out[z] += 1
            units -= 1
            heapq.heappush(heap, (-_tail(float(demand[z]), k + 1), z, k + 1))
        return out

    def balance(
        self, state: PlanningState, forecast: DemandForecast, routed: Collection[int]
    ) -> Balance:
        """The step's supply, forecast, targets, and each zone's movable surplus and deficit."""
        supply = self.supply(state, routed)
        start = state.time + state.lookahead  # the first request time not yet visible
        demand = forecast.expected(start, start + self.window_s)
        goal = self.targets(demand, supply.total)
        have = np.array([len(m) for m in supply.movable], dtype=np.int64) + supply.fixed
        movable = np.array([len(m) for m in supply.movable], dtype=np.int64)
        surplus = np.minimum(movable, np.maximum(have - goal, 0))
        deficit = np.maximum(goal - have, 0)
        return Balance(supply, demand, goal, have, surplus, deficit)

    def transport(
        self, state: PlanningState, forecast: DemandForecast, routed: Collection[int]
    ) -> tuple[Supply, Transport]:
        b = self.balance(state, forecast, routed)
        return b.supply, rebalance(b.surplus, b.deficit, state.city.tt)

    def moves(
        self, state: PlanningState, forecast: DemandForecast, routed: Collection[int]
    ) -> dict[int, int]:
        """Taxi id -> target zone id: the idle taxis the transportation problem moves (from a
        zone, the lowest ids first)."""
        supply, plan = self.transport(state, forecast, routed)
        return assign_moves(state, supply, plan)


def assign_moves(state: PlanningState, supply: Supply, plan: Transport) -> dict[int, int]:
    """Taxi id -> target zone id for the flows of `plan` (from a zone, the lowest ids first)."""
    zones = state.city.zone_ids
    out: dict[int, int] = {}
    for i, ids in enumerate(supply.movable):
        queue = list(ids)
        for j in np.flatnonzero(plan.flows[i]):
            for _ in range(int(plan.flows[i, j])):
                out[queue.pop(0)] = zones[int(j)]
    return out


def _tail(mean: float, k: int) -> float:
    """P(N >= k) for N ~ Poisson(mean)."""
    term, below = math.exp(-mean), 0.0
    for i in range(k):
        below += term
        term *= mean / (i + 1)
    return max(0.0, 1.0 - below)


POLICIES: Mapping[str, Rebalancing] = {
    "lp": Rebalancing("lp"),
    "lookahead": Rebalancing("lookahead", lookahead=True),
}


def get_policy(name: str) -> Rebalancing:
    """The policy `name` (`lp`, `lookahead`), or a `ModevolveError` naming them."""
    if name not in POLICIES:
        raise ModevolveError(f"unknown repositioning {name!r}; choose none, {', '.join(POLICIES)}")
    return POLICIES[name]
