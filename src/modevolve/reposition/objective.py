"""A repositioning objective written in the objective language (issue 24).

Untrusted text (an LLM's answer, the offline library, `simulate --reposition FILE`) defines

    def reposition_cost(self, i, j):
        return self.distMatrix[i][j]        # the cost of moving one idle taxi from zone i to j

reading the step's zones (`self.forecast`, `self.idle`, `self.supply`, `self.target`,
`self.freed`, `self.time`, `self.window`, `self.shortfall`, `self.distMatrix`; zone ids). It
goes through the assignment code's pipeline: `extract_answer`, the allow-list checker (entry
point `REPOSITION_ENTRY`, whose `self` offers only those names), the scalar interpreter with
bounded work, and the same verdicts. Our code keeps the rebalancing LP's targets (the `lp`
policy's supply and Poisson targets) and solves the transportation problem exactly with the
returned move costs (`reposition.lp.rebalance`): only the coefficients change, so the solution
stays whole. A move costing more than `self.shortfall` is never made. With the cost
`self.distMatrix[i][j]` the policy is exactly `lp`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from modevolve.objective_code import (
    CompiledProgram,
    EntryPoint,
    Limits,
    NumericAlgebra,
    ObjectiveCodeError,
    ObjectiveContext,
    Verdict,
    ZoneMatrix,
    check_code,
    extract_answer,
)
from modevolve.objective_code.allowlist import REPOSITION_ATTRS
from modevolve.objective_code.context import ZoneState
from modevolve.reposition.forecast import DemandForecast
from modevolve.reposition.lp import rebalance, unmet_cost
from modevolve.reposition.policy import Rebalancing, assign_moves, get_policy
from modevolve.sim.state import PlanningState

REPOSITION_NAME = "reposition_cost"
REPOSITION_ENTRY = EntryPoint(
    name=REPOSITION_NAME,
    params=("i", "j"),
    returns=True,
    self_attrs=REPOSITION_ATTRS,
    finish="return the cost of moving one idle taxi from zone i to zone j (a number)",
)
#: Per call (one per surplus-deficit zone pair of a step), as tight as a priority function's.
REPOSITION_LIMITS = Limits(
    max_source_chars=8_000,
    max_ast_nodes=3_000,
    max_iterations=5_000,
    max_seconds=0.5,
    max_container=50_000,
    max_str=10_000,
)
#: Interpreter work (loop iterations) allowed over all calls of one step.
MAX_STEP_WORK = 2_000_000
#: A move cost beyond this magnitude is refused (the LP needs sane coefficients).
MAX_COST = 1e9

#: The `lp` policy as a repositioning objective (the seed of a search).
SEED_CODE = """def reposition_cost(self, i, j):
    return self.distMatrix[i][j]  # empty travel time of the move
"""


@dataclass(frozen=True, eq=False)
class RepositionProgram:
    """A checked repositioning objective: its code, description, repair notes and closures."""

    code: str
    description: str
    notes: tuple[str, ...]
    compiled: CompiledProgram = field(repr=False)


def parse_reposition_code(code: str, description: str = "") -> RepositionProgram:
    """Check already extracted code; raise ObjectiveCodeError (with a Verdict) if refused."""
    checked = check_code(code, REPOSITION_LIMITS, REPOSITION_ENTRY)
    return RepositionProgram(checked.source, description, checked.notes, CompiledProgram(checked))


def parse_reposition(text: str) -> RepositionProgram:
    """Extract the code from a raw answer (a fenced block, the paper's JSON, a bare def) and
    check it; raise ObjectiveCodeError if it is refused."""
    try:
        extracted = extract_answer(text)
    except ObjectiveCodeError as exc:
        if exc.verdict.error_kind != "extraction":
            raise
        raise ObjectiveCodeError.of(
            "extraction",
            f"The answer contains no `{REPOSITION_ENTRY.signature}`; answer with that function "
            "in a ```python block.",
        ) from None
    try:
        program = parse_reposition_code(extracted.code, extracted.description)
    except ObjectiveCodeError as exc:
        raise ObjectiveCodeError(exc.verdict.with_notes(extracted.notes)) from None
    return replace(program, notes=tuple(dict.fromkeys((*extracted.notes, *program.notes))))


def move_costs(
    program: RepositionProgram,
    context: ObjectiveContext,
    pairs: list[tuple[int, int]],
    max_work: int = MAX_STEP_WORK,
) -> list[float]:
    """The program's cost of each (zone id, zone id) pair of `context`; raises
    ObjectiveCodeError on a refusal, too much work or a cost that is not a finite number."""
    bound = program.compiled.bind(context, NumericAlgebra(), REPOSITION_LIMITS)
    out: list[float] = []
    for i, j in pairs:
        value = _as_cost(bound.call(i, j))
        if bound.work > max_work:
            raise ObjectiveCodeError.of(
                "too_large",
                f"costing one step's moves needed more than {max_work} loop iterations; "
                f"{REPOSITION_NAME} runs for every pair of zones, so it must be cheap.",
            )
        out.append(value)
    return out


def _as_cost(value: Any) -> float:
    try:
        x = float(value)
    except OverflowError:
        raise ObjectiveCodeError.of(
            "too_large", "the move cost is too large for a float."
        ) from None
    if not math.isfinite(x):
        raise ObjectiveCodeError.of("type", "the move cost must be a finite number.")
    if abs(x) > MAX_COST:
        raise ObjectiveCodeError.of(
            "too_large", f"the move cost {x:.3g} is beyond +-{MAX_COST:.0e}; scale it down."
        )
    return x


def probe_zones() -> ObjectiveContext:
    """A small deterministic repositioning step (five zones 101..105) for checking answers."""
    zones = [101, 102, 103, 104, 105]
    matrix = [[0 if i == j else 60 * abs(i - j) + 7 * ((i * 3 + j) % 4) for j in range(5)]
              for i in range(5)]  # fmt: skip
    state = ZoneState(
        forecast={z: 0.4 * k for k, z in enumerate(zones)},
        idle={z: (3 - k) % 3 for k, z in enumerate(zones)},
        supply={z: (3 - k) % 3 + k % 2 for k, z in enumerate(zones)},
        target={z: k // 2 for k, z in enumerate(zones)},
        freed={z: k % 2 for k, z in enumerate(zones)},
        time=600,
        window=300,
        shortfall=float(max(max(r) for r in matrix) + 1),
    )
    return ObjectiveContext(
        (), (), ZoneMatrix.from_matrix(matrix, zones, cast_int=True), zones=state
    )


def check_reposition(text: str, context: ObjectiveContext | None = None) -> Verdict:
    """Extract, check and run `text` on every pair of zones of `context` (default: a probe
    step); never raises."""
    try:
        program = parse_reposition(text)
        ctx = probe_zones() if context is None else context
        zones = list(ctx.distMatrix)
        move_costs(program, ctx, [(i, j) for i in zones for j in zones if i != j])
    except ObjectiveCodeError as exc:
        return exc.verdict
    return Verdict.success(program.notes)


@dataclass(frozen=True, eq=False)
class ObjectiveRebalancing:
    """The `base` policy's targets with the move costs of `program` (a `Rebalancing` policy's
    `moves` interface, so `RepositioningPlanner` takes either)."""

    program: RepositionProgram
    base: Rebalancing = field(default_factory=lambda: get_policy("lp"))
    name: str = "objective"

    def zones(
        self, state: PlanningState, demand: np.ndarray, supply: Any, goal: np.ndarray
    ) -> ZoneState:
        """The `self` of one step (zone ids as keys)."""
        ids = state.city.zone_ids
        idx = state.city.index
        end = state.time + self.base.window_s
        freed = dict.fromkeys(ids, 0)
        for v in state.vehicles:
            if v.busy and v.available < end:
                freed[v.zone] += 1
        have = [len(m) + int(f) for m, f in zip(supply.movable, supply.fixed, strict=True)]
        return ZoneState(
            forecast={z: float(demand[idx[z]]) for z in ids},
            idle={z: len(supply.movable[idx[z]]) for z in ids},
            supply={z: have[idx[z]] for z in ids},
            target={z: int(goal[idx[z]]) for z in ids},
            freed=freed,
            time=int(state.time),
            window=int(self.base.window_s),
            shortfall=unmet_cost(state.city.tt),
        )

    def moves(self, state: PlanningState, forecast: DemandForecast, routed: Any) -> dict[int, int]:
        """Taxi id -> target zone id; raises ObjectiveCodeError when the program fails."""
        b = self.base.balance(state, forecast, routed)
        ids = state.city.zone_ids
        src = [i for i in range(len(ids)) if b.surplus[i] > 0]
        dst = [j for j in range(len(ids)) if b.deficit[j] > 0]
        costs: dict[tuple[int, int], float] = {}
        if src and dst:
            context = ObjectiveContext(
                (), (), _zone_matrix(state), zones=self.zones(state, b.demand, b.supply, b.goal)
            )
            pairs = [(i, j) for i in src for j in dst]
            values = move_costs(self.program, context, [(ids[i], ids[j]) for i, j in pairs])
            costs = dict(zip(pairs, values, strict=True))
        shortfall = unmet_cost(state.city.tt)
        plan = rebalance(b.surplus, b.deficit, state.city.tt, lambda i, j: costs[i, j], shortfall)
        return assign_moves(state, b.supply, plan)


_MATRICES: dict[int, tuple[Any, ZoneMatrix]] = {}


def _zone_matrix(state: PlanningState) -> ZoneMatrix:
    """`self.distMatrix` of the state's city (built once per city object)."""
    city = state.city
    got = _MATRICES.get(id(city))
    if got is None or got[0] is not city:
        if len(_MATRICES) > 8:
            _MATRICES.clear()
        got = (city, ZoneMatrix.from_matrix(city.tt, city.zone_ids, cast_int=True))
        _MATRICES[id(city)] = got
    return got[1]
