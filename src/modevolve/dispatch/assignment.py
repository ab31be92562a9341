"""Level 1 (the paper's "First-level assignment problem"): min J_1st s.t. sum_v y[v,p] = 1.

Every objective, a manual one or compiled objective code, is first brought to its canonical form
(`modevolve.objective_code.canonical`: constant + linear + separable functions of taxi loads +
pairwise products + residual) and solved by the route its structure allows, recorded per step:

- `linear`: each passenger to a cheapest taxi, ties spread over the least-loaded (exact).
- `load-assignment`: linear + convex functions of each taxi's load (any non-negative weights of
  squares, hinges max(load - c, 0), ...) is a transportation problem with convex loads, solved
  exactly as a rectangular linear assignment of passengers to (taxi, k-th slot) pairs with the
  marginal slot costs f_v(k) - f_v(k-1) (non-decreasing marginals make the optimal slots
  contiguous).
- `milp`: anything else, with an exact linearisation (loads through per-taxi slot binaries,
  never passengers^2 products), warm-started with the `load-assignment` solution of the linear
  + load part, and a deterministic node limit instead of a wall-clock one (`limited` records
  when it bound).

`--tie-seed` adds a perturbation below the objectives' integer resolution so that a user can see
how much the choice among equal optima moves the result (`docs/paper-semantics.md`, "Ties").
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from modevolve.dispatch.fleet_pruning import (
    FLEET_LIMIT,
    checked_chains,
    kept_taxis,
    structural_chains,
    uniform_first_marginal,
)
from modevolve.dispatch.objectives import LinearLoadObjective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.slot_pruning import (
    SlotSolver,
    pruned_slot_assignment,
    slot_bounds,
)
from modevolve.dispatch.zone_flow import (
    hint_rows,
    manual_zone_rows,
    zone_flow,
    zone_flow_assignment,
)
from modevolve.errors import ModevolveError, SettingsError
from modevolve.objective_code.canonical import CanonicalObjective, linear_load
from modevolve.objective_code.pair_terms import linear_rows

if TYPE_CHECKING:
    from modevolve.objective_code.chain_proof import ChainProof
    from modevolve.solvers import Model

#: Level-1 routes, in order of preference.
ROUTES = ("linear", "load-assignment", "milp")
#: `AssignmentSettings.method` values: `auto` picks the route by structure.
METHODS = ("auto", "milp", "assignment")


@runtime_checkable
class ObjectiveBuilder(Protocol):
    """Anything that can state its objective for a step in canonical form (compiled LLM code)."""

    name: str

    def canonical(self, problem: AssignmentProblem) -> CanonicalObjective: ...


Objective = LinearLoadObjective | ObjectiveBuilder


class RouteError(ModevolveError):
    """An explicitly requested level-1 route cannot solve this objective (never a fallback)."""


#: The most (passenger, taxi, load slot) entries one decision step's level-1 problem may have
#: (160 MB of float64): a larger step is refused before anything is allocated, in one line.
MAX_LEVEL1_ENTRIES = 20_000_000


class Level1TooLarge(RouteError):
    """A decision step's level-1 problem is over `MAX_LEVEL1_ENTRIES` (never a fallback)."""


def check_level1_size(n_passengers: int, n_taxis: int, slots: int = 1) -> None:
    """Refuse a level-1 problem of more than `MAX_LEVEL1_ENTRIES` entries before allocating."""
    entries = n_passengers * n_taxis * slots
    if entries > MAX_LEVEL1_ENTRIES:
        what = f"{n_passengers:,} passengers x {n_taxis:,} taxis"
        what += f" x {slots:,} load slots" if slots > 1 else ""
        raise Level1TooLarge(
            f"a decision step is too large for level 1: {what} = {entries:,} entries, over the "
            f"limit of {MAX_LEVEL1_ENTRIES:,}; use a shorter --interval or fewer passengers "
            "per step"
        )


@dataclass(frozen=True)
class AssignmentSettings:
    """Level-1 settings. The paper used Gurobi with a 10 s limit and MIPGap 0.05; we solve
    exactly, and bound the MILP route by `node_limit` (deterministic) rather than by wall
    clock. `time_limit` (seconds, None = none) is an opt-in safety net whose result depends on
    the machine; `method`: "auto" (by structure), "milp" (always the MILP) or "assignment"
    (the load-assignment route, an error for objectives it cannot solve)."""

    backend: str = "highs"
    time_limit: float | None = None
    node_limit: int = 5_000
    mip_gap: float = 1e-9
    tie_seed: int | None = None
    threads: int = 1
    method: str = "auto"

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise SettingsError(
                f"--level1 must be one of {', '.join(METHODS)}, not {self.method!r}"
            )
        if self.time_limit is not None and self.time_limit <= 0:
            raise SettingsError(f"time_limit must be positive, got {self.time_limit}")
        if self.node_limit < 1:
            raise SettingsError(f"node_limit must be at least 1, got {self.node_limit}")
        if not 0 <= self.mip_gap < 1:
            raise SettingsError(f"mip_gap must be in [0, 1), got {self.mip_gap}")


@dataclass(frozen=True)
class AssignmentResult:
    """Which taxi serves each passenger (index into `problem.taxi_ids` per passenger column).

    `info` holds the route taken (`route`), why (`route_reason`), whether a work limit bound
    (`limited`) and the canonical form's size."""

    taxi_of: np.ndarray
    status: str
    objective: float | None
    build_s: float
    solve_s: float
    fallback: str | None = None
    info: dict[str, Any] = field(default_factory=dict)


def canonical_objective(objective: Objective, problem: AssignmentProblem) -> CanonicalObjective:
    """The step's objective in canonical form (manual objectives directly, code compiled)."""
    if isinstance(objective, LinearLoadObjective):
        return linear_load(objective.cost_matrix(problem), objective.load_weight)
    return objective.canonical(problem)


def choose_route(canon: CanonicalObjective, method: str = "auto") -> tuple[str, str]:
    """(route, reason) for a canonical objective under `method` (see the module docstring)."""
    if method == "milp":
        return "milp", "requested (--level1 milp)"
    if canon.is_linear:
        return "linear", "linear objective"
    if canon.is_separable and canon.is_convex_in_loads():
        return "load-assignment", "linear + convex functions of taxi loads"
    if canon.residual is not None:
        why = "max/min/abs of assignment expressions"
    elif canon.n_pairs:
        why = f"{canon.n_pairs} products of assignment variables"
    else:
        why = "non-convex functions of taxi loads"
    if method == "assignment":
        raise RouteError(f"--level1 assignment cannot solve this objective: it has {why}")
    return "milp", why


def solve_assignment(
    problem: AssignmentProblem, objective: Objective, settings: AssignmentSettings
) -> AssignmentResult:
    """Solve level 1 by the route the objective's structure allows; report everything."""
    t0 = time.perf_counter()
    nv, npas = problem.n_taxis, problem.n_passengers
    reduce = settings.tie_seed is None and settings.method == "auto" and nv * npas > FLEET_LIMIT
    if reduce and npas <= ZONE_FLOW_MAX_PASSENGERS:
        by_zone = zone_table_flow(problem, objective, t0)
        if by_zone is not None:
            return by_zone  # from the zone tables: no taxis x passengers matrix is built
    check_level1_size(npas, nv)
    kept = manual_kept_taxis(problem, objective) if reduce else None
    keep = None if kept is None else kept[0]
    if kept is not None:  # the manual objective is built on the kept taxis only
        assert isinstance(objective, LinearLoadObjective)
        problem = taxi_subset(problem, kept[0])
        if kept[1] is None:
            canon = canonical_objective(objective, problem)
        else:  # its rows, already computed (the same entries as on the subset)
            canon = linear_load(kept[1], objective.load_weight)
    elif reduce and (pre := code_prekept_taxis(problem, objective)) is not None:
        keep, canon = pre  # proven objective code, compiled on the kept taxis only
        if keep is not None:
            problem = taxi_subset(problem, keep)
    else:
        canon = canonical_objective(objective, problem)
        if reduce and not isinstance(objective, LinearLoadObjective):
            keep = code_kept_taxis(canon, problem)
            if keep is not None:
                canon = _with_rows(canon, np.asarray(canon.linear)[keep])
                problem = taxi_subset(problem, keep)
    if settings.tie_seed is not None:
        canon = canon.with_linear(tie_perturbation(nv, npas, settings.tie_seed))
    res = _solve_canonical(problem, canon, settings, t0, zones=reduce)
    if keep is None:
        return res
    res.info["fleet_kept"] = int(keep.size)
    taxi_of = keep[res.taxi_of] if (res.taxi_of >= 0).all() else res.taxi_of
    return dataclasses.replace(res, taxi_of=taxi_of)


def zone_table_flow(
    problem: AssignmentProblem, objective: Objective, t0: float
) -> AssignmentResult | None:
    """A step whose costs are zone-separable by what is known before any matrix (a manual
    objective with a load square, `zone_flow.manual_zone_rows`; objective code whose
    `chain_proof` shows the form, `code_zone_rows`), solved as a flow over the zones from the
    step's zone tables, without any taxis x passengers matrix; None otherwise."""
    if isinstance(objective, LinearLoadObjective):
        w = float(objective.load_weight)
        rows = manual_zone_rows(problem, objective.weights, w)
        constant, hint = 0.0, hint_rows(problem.start, problem.previous_zone)
    else:
        code = code_zone_rows(problem, objective)
        if code is None:
            return None
        rows, w, constant, hint = code
    if rows is None:
        return None
    t1 = time.perf_counter()
    taxi_of = zone_flow(*rows, w, hint, problem.previous_taxi)
    if taxi_of is None:
        return None
    a, b, pos = rows
    load = np.bincount(taxi_of, minlength=problem.n_taxis)
    chosen = a[pos[taxi_of], np.arange(taxi_of.size)] + b[taxi_of]
    value = constant + float(chosen.sum()) + w * float((load.astype(np.float64) ** 2).sum())
    info: dict[str, Any] = {
        "route": "load-assignment",
        "route_reason": "linear + convex functions of taxi loads",
        "limited": False,
        "zone_flow": True,
    }
    solve_s = time.perf_counter() - t1
    return AssignmentResult(taxi_of, "optimal", value, t1 - t0, solve_s, None, info)


def code_zone_rows(
    problem: AssignmentProblem, objective: Objective
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], float, float, np.ndarray | None] | None:
    """Objective code whose `chain_proof` shows it zone-separable (every cost
    g(zone, passenger) + slope * arrival_time, every value exact, for a taxi available no
    earlier than every request, strictly later where `zone_strict`) on a step: ((A, b, pos)
    as `zone_flow.zone_flow` takes them, the load weight, the constant, the warm start), or
    None. The taxis are grouped by start zone and by whether the form applies to them; the
    others must all be available at one time (the idle taxis of an online step, available at
    the decision, when some request was made at that very second), and form groups of their
    own whose rows are identical. A holds one row per group, compiled on one taxi of the group
    made available at the group's least available time t, and b = slope * (available - t) (0
    in the other groups). Row-local costs (the proof) make A the very rows those taxis have."""
    proof = getattr(objective, "chain_proof", None)
    if proof is None or proof.zone_slope is None or proof.load_weight <= 0:
        return None
    if not problem.n_taxis or not problem.n_passengers or not np.size(problem.tt):
        return None
    bound = step_bound(problem)
    avail = problem.available.astype(np.int64)
    latest = int(problem.request.max())
    formed = avail > latest if proof.zone_strict else avail >= latest
    others = avail[~formed]
    if others.size and (others != others[0]).any():
        return None
    t_formed = int(avail[formed].min()) if formed.any() else latest + 1
    requests = (int(problem.request.min()), latest)
    if not proof.holds_on(bound, float(np.min(problem.tt))):
        return None
    if not proof.zone_tables_on(bound, t_formed, requests):
        return None
    assert isinstance(objective, ObjectiveBuilder)
    group = problem.start.astype(np.int64) * 2 + (~formed).astype(np.int64)
    keys, first, pos = np.unique(group, return_index=True, return_inverse=True)
    made = np.where(keys % 2 == 0, t_formed, others[0] if others.size else t_formed)
    heads = dataclasses.replace(taxi_subset(problem, first), available=made.astype(np.int64))
    rows = proven_rows(objective, heads, proof)
    if rows is None:
        return None
    a, constant = rows
    w = float(proof.load_weight)
    b = np.where(formed, proof.zone_slope * (avail - t_formed).astype(np.float64), 0.0)
    hint = None
    if problem.previous_zone is not None:  # a previous zone's first group (its busy taxis)
        at = np.searchsorted(keys, problem.previous_zone * 2)
        near = np.minimum(at, keys.size - 1)
        hint = np.where(
            (problem.previous_zone >= 0) & (keys[near] // 2 == problem.previous_zone), near, -1
        )
    return (a, b, pos), w, constant, hint


def proven_rows(
    objective: ObjectiveBuilder, heads: AssignmentProblem, proof: ChainProof
) -> tuple[np.ndarray, float] | None:
    """The zone tables' rows (the linear costs of `heads`) and constant: `proven_compile`'s,
    or the proof's linear term evaluated on the step's arrays (`objective_code.pair_terms`)
    once those have been the compiler's bit for bit on a step of this objective (zone tables
    hold exact values, so the two agree wherever they apply: the first step checks it, and
    an objective whose terms ever differ keeps the compiler). None where the compile is not
    the proof's."""
    checked = getattr(objective, "terms_checked", False)
    fast = None
    if checked is not False:
        fast = linear_rows(
            proof.linear, heads.start, heads.available, heads.origin, heads.destination,
            heads.request, heads.tt,
        )  # fmt: skip
        if checked and fast is not None:
            return fast, proof.constant
    canon = proven_compile(objective, heads, proof.load_weight)
    if canon is None:
        return None
    a = np.asarray(canon.linear, dtype=np.float64)
    if checked is None:
        same = fast is not None and np.array_equal(fast, a) and proof.constant == canon.constant
        objective.terms_checked = same  # type: ignore[attr-defined]
    return a, float(canon.constant)


def proven_compile(
    objective: ObjectiveBuilder, problem: AssignmentProblem, load_weight: float
) -> CanonicalObjective | None:
    """`objective` compiled on `problem` where the compile agrees with its chain proof: the
    vectorising compiler (the scalar interpreter's limits depend on the fleet's size) and a
    uniform load square of the proof's weight; None otherwise."""
    canon = objective.canonical(problem)
    if getattr(objective, "last_compile", ("vectorized",))[0] != "vectorized":
        return None
    m1 = uniform_first_marginal(canon)
    if m1 is None or abs(m1 - load_weight) > 1e-9 * max(1.0, abs(m1)):
        return None
    return canon


def taxi_subset(problem: AssignmentProblem, rows: np.ndarray) -> AssignmentProblem:
    """The step with only the taxis `rows` (indices, in order)."""
    return dataclasses.replace(
        problem,
        taxi_ids=problem.taxi_ids[rows],
        start=problem.start[rows],
        available=problem.available[rows],
    )


def manual_kept_taxis(
    problem: AssignmentProblem, objective: Objective
) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The taxis `fleet_pruning.kept_taxis` keeps for a manual objective (costs sorted along
    the chains by construction) and their cost rows if computed, or None."""
    if not isinstance(objective, LinearLoadObjective):
        return None
    if not structural_chains(objective.weights, objective.load_weight):
        return None
    return kept_taxis(
        problem.start,
        problem.available,
        problem.n_passengers,
        float(objective.load_weight),
        lambda rows: objective.cost_matrix(taxi_subset(problem, rows)),
    )


def code_kept_taxis(canon: CanonicalObjective, problem: AssignmentProblem) -> np.ndarray | None:
    """The taxis kept for a compiled objective whose costs are checked sorted along the chains
    and whose load part is the same convex function for every taxi, or None."""
    m1 = uniform_first_marginal(canon)
    if m1 is None or not checked_chains(canon, problem.start, problem.available):
        return None
    lin = canon.linear
    kept = kept_taxis(
        problem.start, problem.available, problem.n_passengers, m1, lambda rows: lin[rows]
    )
    return None if kept is None else kept[0]


def code_prekept_taxis(
    problem: AssignmentProblem, objective: Objective
) -> tuple[np.ndarray | None, CanonicalObjective] | None:
    """Objective code with a `chain_proof` (row-local costs sorted along the chains, finite on
    this step), compiled on the taxis `kept_taxis` keeps without compiling it on the others:
    (the kept taxis or None for all, the step's canonical form on them), or None where the
    proof is missing or its compiled form disagrees with it (the caller then compiles on the
    whole fleet and checks there)."""
    proof = getattr(objective, "chain_proof", None)
    if proof is None or proof.load_weight < 0:
        return None
    least = float(np.min(problem.tt)) if np.size(problem.tt) else 0.0
    if not proof.holds_on(step_bound(problem), least):
        return None
    assert isinstance(objective, ObjectiveBuilder)
    got: list[tuple[np.ndarray, CanonicalObjective]] = []

    def compiled(rows: np.ndarray) -> CanonicalObjective:
        canon = proven_compile(objective, taxi_subset(problem, rows), proof.load_weight)
        if canon is None:
            raise _Disagrees
        return canon

    def costs_of(rows: np.ndarray) -> np.ndarray:
        got.append((rows, compiled(rows)))
        return np.asarray(got[-1][1].linear)

    npas = problem.n_passengers
    try:
        kept = kept_taxis(problem.start, problem.available, npas, proof.load_weight, costs_of)
        if kept is None:  # nothing dropped: the whole fleet, if compiled in one piece
            if len(got) != 1 or got[0][0].size != problem.n_taxis:
                return None
            rows, canon = got[0]
            return None, _with_rows(canon, np.asarray(canon.linear)[np.argsort(rows)])
        keep, linear = kept
        if linear is None:
            return keep, compiled(keep)
        return keep, _with_rows(got[-1][1], linear)
    except _Disagrees:
        return None


class _Disagrees(Exception):
    """A compiled form that does not match its chain proof (never seen: a guard)."""


def _with_rows(canon: CanonicalObjective, linear: np.ndarray) -> CanonicalObjective:
    """`canon`'s uniform load square and constant over the taxi rows `linear`."""
    w = canon.is_uniform_square if canon.loads else 0.0
    assert w is not None
    return linear_load(linear, w, canon.constant)


def step_bound(problem: AssignmentProblem) -> float:
    """The largest magnitude of any number objective code can read in `problem` (the `B` of
    `objective_code.chain_proof.ChainProof.holds_on`)."""
    parts = [problem.available, problem.request, problem.tt, np.asarray(problem.zone_ids)]
    return max(
        (float(np.abs(np.asarray(a, dtype=np.float64)).max()) for a in parts if np.size(a)),
        default=0.0,
    )


def _solve_canonical(
    problem: AssignmentProblem,
    canon: CanonicalObjective,
    settings: AssignmentSettings,
    t0: float,
    zones: bool = False,
) -> AssignmentResult:
    """Level 1 on a step's canonical objective by the route its structure allows; `zones`: a
    load assignment may be solved as a flow over the taxis' start zones (`zone_flow`)."""
    npas = problem.n_passengers
    route, reason = choose_route(canon, settings.method)
    info: dict[str, Any] = {"route": route, "route_reason": reason, "limited": False}
    info.update(canon.size())
    t1 = time.perf_counter()
    if npas == 0:
        empty = np.zeros(0, dtype=np.int64)
        return AssignmentResult(empty, "optimal", 0.0, t1 - t0, 0.0, None, info)
    if route == "linear":
        taxi_of = spread_argmin(canon.linear)
        return _done(canon, taxi_of, "optimal", t1 - t0, t1, info)
    if route == "load-assignment":
        taxi_of = load_assignment(canon, problem.start if zones else None, problem.previous_zone)
        return _done(canon, taxi_of, "optimal", t1 - t0, t1, info)
    return _solve_milp(problem, canon, settings, info, t0)


def _done(
    canon: CanonicalObjective,
    taxi_of: np.ndarray,
    status: str,
    build_s: float,
    t1: float,
    info: dict[str, Any],
) -> AssignmentResult:
    value = assignment_value(canon, taxi_of)
    return AssignmentResult(taxi_of, status, value, build_s, time.perf_counter() - t1, None, info)


def assignment_value(canon: CanonicalObjective, taxi_of: np.ndarray) -> float:
    """`canon.value` of an assignment, without its taxis x passengers matrix when that is the
    very same number: a separable objective whose chosen linear costs are integers (with a
    total below 2^52 every order of summing them is exact, so the P chosen entries add up to
    what the matrix's zeros and entries do)."""
    nv = canon.n_taxis
    if canon.is_separable and taxi_of.size:
        chosen = canon.linear[taxi_of, np.arange(taxi_of.size)]
        if bool((chosen == np.round(chosen)).all()) and float(np.abs(chosen).sum()) < 2.0**52:
            value = canon.constant + float(chosen.sum())
            if canon.loads:
                load = np.bincount(taxi_of, minlength=nv)
                table = canon.load_table(int(load.max()))
                value += float(table[np.arange(nv), load].sum())
            return value
    return canon.value(assignment_matrix(taxi_of, nv))


def assignment_matrix(taxi_of: np.ndarray, n_taxis: int) -> np.ndarray:
    """The 0/1 taxis x passengers matrix of an assignment."""
    x = np.zeros((n_taxis, len(taxi_of)))
    x[taxi_of, np.arange(len(taxi_of))] = 1.0
    return x


def _solve_milp(
    problem: AssignmentProblem,
    canon: CanonicalObjective,
    settings: AssignmentSettings,
    info: dict[str, Any],
    t0: float,
) -> AssignmentResult:
    from modevolve.solvers import SolveStatus, get_backend  # the MILP route only

    nv, npas = problem.n_taxis, problem.n_passengers
    start = assignment_matrix(load_assignment(canon.separable_part()), nv).ravel()
    model = build_milp(canon)
    build_s = time.perf_counter() - t0
    backend = get_backend(settings.backend)
    res = backend.solve(
        model,
        time_limit=settings.time_limit,
        mip_rel_gap=settings.mip_gap,
        threads=settings.threads,
        node_limit=settings.node_limit,
        start=start,
    )
    info.update(
        n_vars=res.n_vars, n_rows=res.n_rows, mip_gap=res.mip_gap, nodes=res.nodes,
        limited=res.status.limited,
    )  # fmt: skip
    if res.status in (SolveStatus.WORK_LIMIT_NO_SOLUTION, SolveStatus.TIME_LIMIT_NO_SOLUTION):
        # the warm start is feasible: keep it rather than failing the step
        taxi_of = np.argmax(start.reshape(nv, npas) > 0.5, axis=0)
        info["message"] = res.message + "; kept the warm start"
        return AssignmentResult(
            taxi_of, res.status.value, canon.value(start.reshape(nv, npas)), build_s,
            res.wall_s, info=info,
        )  # fmt: skip
    if not res.status.has_solution:
        info["message"] = res.message
        return AssignmentResult(
            np.full(npas, -1), res.status.name.lower(), None, build_s, res.wall_s, info=info
        )
    assert res.values is not None
    y = np.asarray(res.values[: nv * npas]).reshape(nv, npas)
    taxi_of = np.argmax(y > 0.5, axis=0)
    if not np.all(y[taxi_of, np.arange(npas)] > 0.5):
        raise RuntimeError("solver returned a solution that assigns a passenger to no taxi")
    status = "optimal" if res.status is SolveStatus.OPTIMAL else res.status.value
    return AssignmentResult(taxi_of, status, res.objective, build_s, res.wall_s, info=info)


def _assignment_rows(n_taxis: int, n_pass: int) -> tuple[np.ndarray, ...]:
    """CSR rows 'sum_v y[v,p] = 1' with y laid out taxi-major: y[v,p] = v * n_pass + p."""
    indices = (np.arange(n_taxis)[None, :] * n_pass + np.arange(n_pass)[:, None]).ravel()
    indptr = np.arange(0, n_pass * n_taxis + 1, n_taxis)
    ones = np.ones(n_pass)
    return indptr, indices, np.ones(n_pass * n_taxis), ones, ones


def build_milp(canon: CanonicalObjective) -> Model:
    """An exact MILP of a canonical objective under 'each passenger exactly one taxi'.

    A uniform load square uses the solver layer's convex increments; other load functions get
    per-taxi slot binaries z[v,k] (load_v = sum_k z[v,k], cost sum_k f_v'(k) z[v,k], ordered
    z[v,k] >= z[v,k+1] where f_v is not convex); pairwise products and the residual are lowered
    exactly by the solver layer. A residual's variables belong to the model it was built on,
    which is then reused (its first V*P variables are y)."""
    from modevolve.solvers import Expr, Model, quicksum  # the MILP route only

    nv, npas = canon.n_taxis, canon.n_passengers
    n = nv * npas
    residual = canon.residual
    if isinstance(residual, Expr) and isinstance(residual._model, Model):
        model = residual._model
        if model.n_vars < n or model.n_rows:
            raise ValueError("the residual's model must start with the V*P assignment binaries")
    else:
        model = Model("level1")
        model.add_binaries(n, "y")
    model.add_rows(*_assignment_rows(nv, npas))
    model.add_linear_objective(np.arange(n), canon.linear.ravel())
    constant = canon.constant
    w = canon.is_uniform_square
    if w is not None and w > 0:
        model.add_convex_squares(np.arange(0, n + 1, npas), np.arange(n), 1.0, w)
    elif canon.loads:
        constant += _add_load_slots(model, canon)
    expr: Any = constant
    if canon.pairs is not None:
        i, j, q = canon.pairs
        expr = expr + quicksum(
            float(c) * (model.var(int(a)) * model.var(int(b)))
            for a, b, c in zip(i, j, q, strict=True)
        )
    if canon.residual is not None:
        expr = expr + canon.residual
    model.set_objective(expr, "min")
    return model


def _add_load_slots(model: Model, canon: CanonicalObjective) -> float:
    """Per-taxi load functions as slot binaries; returns the constant sum_v f_v(0)."""
    npas = canon.n_passengers
    table = canon.load_table(npas)
    marg = np.diff(table, axis=1)
    scale = max(1.0, float(np.abs(table).max()))
    convex = np.asarray((np.diff(marg, axis=1) >= -1e-9 * scale).all(axis=1))
    for v in np.flatnonzero(np.any(marg != 0, axis=1)):
        z = model.add_binaries(npas, f"load{v}_")
        y = np.arange(v * npas, (v + 1) * npas)
        model.add_rows([0, 2 * npas], np.concatenate([y, z]),
                       np.concatenate([np.ones(npas), -np.ones(npas)]), [0.0], [0.0])  # fmt: skip
        model.add_linear_objective(z, marg[v])
        if not convex[v] and npas > 1:
            m = npas - 1
            ip = np.arange(0, 2 * m + 1, 2)
            ix = np.stack([z[:-1], z[1:]], axis=1).ravel()
            data = np.tile([1.0, -1.0], m)
            model.add_rows(ip, ix, data, np.zeros(m), np.full(m, np.inf))
    return float(table[:, 0].sum())


def tie_perturbation(n_taxis: int, n_pass: int, seed: int) -> np.ndarray:
    """Costs in [0, 0.25/P): any assignment's total perturbation is below 0.25, under the integer
    resolution of the objectives, so it only breaks ties between equal optima."""
    rng = np.random.default_rng(seed)
    return rng.random((n_taxis, n_pass)) * (0.25 / max(n_pass, 1))


def max_useful_load(cost: np.ndarray, weight: float) -> int:
    """An upper bound on any taxi's load at an optimum of cost + weight * sum_v load_v^2.

    Moving a passenger from a taxi of load k to the least-loaded other taxi (load <= P // V) must
    not pay: weight (2k - 1) <= weight (2 L + 1) + range(cost), so k <= P // V + 1 + range / 2w.
    """
    nv, npas = (int(k) for k in cost.shape)
    if weight <= 0 or npas == 0:
        return npas
    spread = float(cost.max() - cost.min())
    return int(min(npas, npas // nv + 2 + int(np.ceil(spread / (2 * weight)))))


def load_assignment(
    canon: CanonicalObjective,
    zones: np.ndarray | None = None,
    previous: np.ndarray | None = None,
) -> np.ndarray:
    """Linear + convex loads exactly: passengers to (taxi, slot) pairs by linear assignment.

    Exact when each taxi's marginal slot costs are non-decreasing; for other load functions the
    answer is still a feasible assignment (used as the MILP route's warm start). With `zones`
    (each taxi's start zone), a uniform load square over zone-separable costs is solved as a
    flow over the zones instead (`zone_flow`: the same optimal value; `previous`, each
    passenger's previous zone, is its warm start)."""
    cost = canon.linear
    nv, npas = cost.shape
    if npas == 0:
        return np.zeros(0, dtype=np.int64)
    if not canon.loads:
        return spread_argmin(cost)
    w = canon.is_uniform_square
    big = npas * nv > ZONE_FLOW_MIN_ENTRIES and npas <= ZONE_FLOW_MAX_PASSENGERS
    if w is not None and w > 0 and zones is not None and big:
        by_zone = zone_flow_assignment(cost, zones, w, previous)
        if by_zone is not None:
            return by_zone
    if w is not None and w > 0:
        k = max_useful_load(cost, w)
        slots = np.broadcast_to(w * (2 * np.arange(1, k + 1) - 1), (nv, k))
        bounds = None
    else:
        marg = np.diff(canon.load_table(npas), axis=1)
        bounds = bound, cap = slot_bounds(cost, marg)
        k = max(1, int(cap.max()))
        slots = marg[:, :k]
        if npas * nv * k > BLOCK_LIMIT:
            taxi_of = _block_transportation(cost, slots, cap, bound)
            if taxi_of is not None:
                return taxi_of
    if npas * nv * k > DENSE_LIMIT:
        pruned = pruned_slot_assignment(cost, slots, slot_solver(), DENSE_LIMIT * 10, bounds)
        if pruned is not None:
            return pruned
    check_level1_size(npas, nv, k)
    big = (cost.T[:, :, None] + slots[None, :, :]).reshape(npas, nv * k)
    rows, cols = slot_solver()(big)
    taxi_of = np.empty(npas, dtype=np.int64)
    taxi_of[rows] = cols // k
    return taxi_of


def slot_solver() -> SlotSolver:
    """scipy's `linear_sum_assignment`, loaded on the first call. `import scipy.optimize` costs
    ~0.4 s (linprog, linalg, fft...), most of a small simulation's whole process, so the solver's
    own compiled module (`scipy.optimize._lsap`) is loaded by itself when scipy ships it that way;
    otherwise (another scipy layout) the public import. Either is the same C solver. A planner
    that may assign slots calls this when it is made, so that no simulation's timings include it."""
    global _SLOT_SOLVER
    if _SLOT_SOLVER is None:
        _SLOT_SOLVER = _load_lsap() or _public_lsap()
    return _SLOT_SOLVER


_SLOT_SOLVER: SlotSolver | None = None
_LSAP = "scipy.optimize._lsap"


def _public_lsap() -> SlotSolver:
    from scipy.optimize import linear_sum_assignment

    solver: SlotSolver = linear_sum_assignment
    return solver


def _load_lsap() -> SlotSolver | None:
    """`linear_sum_assignment` from scipy's compiled `_lsap` module alone, without running
    `scipy/optimize/__init__.py`; None where scipy has no such extension module. It is entered in
    `sys.modules` under its own name, so a later `import scipy.optimize` reuses it."""
    import importlib.machinery
    import importlib.util
    import sys

    loaded = sys.modules.get(_LSAP)
    if loaded is None:
        scipy_spec = importlib.util.find_spec("scipy")
        if scipy_spec is None or not scipy_spec.submodule_search_locations:
            return None
        folder = Path(next(iter(scipy_spec.submodule_search_locations))) / "optimize"
        files = [
            folder / f"_lsap{suffix}"
            for suffix in importlib.machinery.EXTENSION_SUFFIXES
            if (folder / f"_lsap{suffix}").is_file()
        ]
        if not files:
            return None
        loader = importlib.machinery.ExtensionFileLoader(_LSAP, str(files[0]))
        spec = importlib.util.spec_from_file_location(_LSAP, files[0], loader=loader)
        if spec is None:
            return None
        try:
            loaded = importlib.util.module_from_spec(spec)
            loader.exec_module(loaded)
        except ImportError:
            return None
        sys.modules[_LSAP] = loaded
    solver = getattr(loaded, "linear_sum_assignment", None)
    return solver if callable(solver) else None


#: Above this many (passenger, taxi, slot) entries, load functions whose marginal slot costs
#: come in runs of equal values (hinges, piecewise-linear loads) are solved as a transportation
#: problem over the runs.
BLOCK_LIMIT = 2_000_000


def _block_transportation(
    cost: np.ndarray, slots: np.ndarray, cap: np.ndarray, bound: np.ndarray
) -> np.ndarray | None:
    """Slots of one taxi with equal marginal cost are interchangeable: a transportation problem
    with one column per run of equal slots (capacity = run length), solved by the simplex. Its
    constraint matrix is totally unimodular, so a vertex is an integral assignment; None when
    the runs do not make it smaller, or (never seen) the vertex is not integral. Only the
    (passenger, run) pairs within `slot_bounds`' bound become variables (no optimum uses
    others)."""
    nv, npas = cost.shape
    taxis, values, sizes = [], [], []
    for v in range(nv):
        row = slots[v, : max(int(cap[v]), 1)]
        starts = np.flatnonzero(np.r_[True, np.diff(row) != 0])
        ends = np.r_[starts[1:], len(row)]
        taxis.append(np.full(len(starts), v))
        values.append(row[starts])
        sizes.append(ends - starts)
    taxi_b, value_b, size_b = np.concatenate(taxis), np.concatenate(values), np.concatenate(sizes)
    nb = len(taxi_b)
    if nb * 4 > nv * slots.shape[1]:
        return None
    full = (cost[taxi_b, :] + value_b[:, None]).T  # (passenger, run)
    limit = bound if np.isfinite(bound).all() else np.full(npas, np.inf)
    tol = 1e-9 * max(1.0, float(np.abs(full).max()))
    p_idx, b_idx = np.nonzero(full <= limit[:, None] + tol)
    from scipy.optimize import linprog  # at first use (as `load_assignment`'s solver)
    from scipy.sparse import coo_matrix

    n = len(p_idx)
    cols = np.arange(n)
    a_eq = coo_matrix((np.ones(n), (p_idx, cols)), shape=(npas, n))
    a_ub = coo_matrix((np.ones(n), (b_idx, cols)), shape=(nb, n))
    res = linprog(
        full[p_idx, b_idx], A_ub=a_ub.tocsr(), b_ub=size_b.astype(float), A_eq=a_eq.tocsr(),
        b_eq=np.ones(npas), bounds=(0, 1), method="highs-ds",
    )  # fmt: skip
    if res.status != 0:
        return None
    chosen = res.x > 0.5
    if not (np.allclose(res.x[chosen], 1.0, atol=1e-7) and np.allclose(res.x[~chosen], 0.0)):
        return None
    taxi_of = np.full(npas, -1, dtype=np.int64)
    taxi_of[p_idx[chosen]] = taxi_b[b_idx[chosen]]
    return taxi_of if (taxi_of >= 0).all() else None


#: A step of up to this many passengers whose costs the zone tables give exactly is solved from
#: them (`zone_table_flow`) whatever `MAX_LEVEL1_ENTRIES` says of its taxis x passengers matrix,
#: which is never built (a Chicago day's evening: 5,002 queued passengers x 4,000 taxis); more
#: passengers than this in one step are refused as before.
ZONE_FLOW_MAX_PASSENGERS = 50_000

#: Above this many taxis x passengers a step's uniform load square over zone-separable costs is
#: solved as a flow over the zones (`zone_flow`); up to it the slot assignment is cheaper.
ZONE_FLOW_MIN_ENTRIES = 20_000

#: Above this many (passenger, taxi, slot) entries the slot assignment is solved on the columns
#: an optimum can use (`modevolve.dispatch.slot_pruning`); up to it, on the full matrix.
DENSE_LIMIT = 200_000


def solve_linear_load(
    problem: AssignmentProblem, objective: LinearLoadObjective, tie_seed: int | None = None
) -> AssignmentResult:
    """Exact level 1 for a manual (linear + load square) objective by its fast route."""
    return solve_assignment(problem, objective, AssignmentSettings(tie_seed=tie_seed))


def spread_argmin(cost: np.ndarray) -> np.ndarray:
    """Each passenger (column) to a cheapest taxi (row); among equally cheap taxis the one with the
    fewest passengers so far, then the smallest index. Every choice is optimal for a purely linear
    objective; spreading ties avoids stacking a whole batch on the first of many identical taxis
    (which a MILP solver's vertex choice rarely does either)."""
    nv, npas = cost.shape
    tied = cost <= cost.min(axis=0) + 1e-9
    n_tied = tied.sum(axis=0)
    if not n_tied.all():
        raise ValueError("a passenger has no taxi with a comparable cost (NaN)")
    taxi_of: np.ndarray = np.argmax(tied, axis=0).astype(np.int64)
    many = np.flatnonzero(n_tied > 1)
    if not many.size:
        return taxi_of
    # passenger p's choice is among the first p + 1 tied taxis (at most p taxis are loaded
    # before it), so no passenger needs more candidates than that
    cols, rows = np.nonzero(tied[:, many].T)
    keep = np.arange(cols.size) - np.searchsorted(cols, cols) <= many[cols]
    cands = np.split(rows[keep], np.flatnonzero(np.diff(cols[keep])) + 1)
    load = [0] * nv
    multi = dict(zip(many.tolist(), cands, strict=True))
    out = taxi_of.tolist()
    for p in range(npas):
        c = multi.get(p)
        if c is None:
            v = out[p]
        else:
            v = min(c.tolist(), key=load.__getitem__)
            out[p] = v
        load[v] += 1
    taxi_of = np.array(out, dtype=np.int64)
    return taxi_of
