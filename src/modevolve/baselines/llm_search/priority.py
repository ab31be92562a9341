"""Priority functions: the heuristics that FunSearch and EoH evolve, and the matcher that uses them.

An LLM writes `def priority(self, v, p):` returning the score of giving passenger `p` to taxi `v`
(**lower is better**, a cost like the paper's objective), reading the blueprint's names
(`self.taxi[v].start_pos/arrival_time/index`, `self.passenger[p].origin/destination/arrTime/index`,
`self.distMatrix[o][d]`, `self.M`). The text is untrusted: it is extracted, checked by the
objective-code allow-list (entry point `PRIORITY_ENTRY`) and run by its interpreter over numbers,
with bounded work per call and per step. Nothing is `exec`uted.

The matcher has no optimiser (the paper's LLM-only methods): at each decision step it scores
every (taxi, passenger) pair and repeatedly takes the best remaining pair (`best-pair`, ties to
the earlier passenger, then the lower taxi id); the taxi then stands at the passenger's
destination, available at the drop-off, and its scores for the remaining passengers are
recomputed, so a taxi can take several passengers in a step, in the order it takes them (that
order is its route; no level-2 sequencing). `fifo` is the simpler rule: passengers in request
order, each to its best-scoring taxi. A priority function that fails at a step (refused, too
much work, not a number) makes that step fall back to nearest-taxi greedy; the verdict is kept.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.objective_code import (
    BoundProgram,
    CompiledProgram,
    EntryPoint,
    ErrorTally,
    Limits,
    NumericAlgebra,
    ObjectiveCodeError,
    ObjectiveContext,
    PassengerInfo,
    TaxiInfo,
    Verdict,
    ZoneMatrix,
    check_code,
    extract_answer,
    probe_context,
)
from modevolve.scenarios import Scenario
from modevolve.sim import Plan, PlanningState, Semantics, SimResult, simulate

PRIORITY_NAME = "priority"
#: The entry point LLM answers must define (FunSearch's `priority_vN` names are accepted too).
PRIORITY_ENTRY = EntryPoint(
    name=PRIORITY_NAME,
    params=("v", "p"),
    returns=True,
    self_attrs=("distMatrix", "taxi", "passenger", "M"),
    finish="return the score of giving passenger p to taxi v (a number, lower is better)",
)
#: Per call: a priority is evaluated for every pair of a step, so its caps are much tighter than
#: an objective's (which is built once per step).
PRIORITY_LIMITS = Limits(
    max_source_chars=8_000,
    max_ast_nodes=3_000,
    max_iterations=5_000,
    max_seconds=0.5,
    max_container=50_000,
    max_str=10_000,
)
#: Interpreter work (loop iterations) allowed over all calls of one step.
MAX_STEP_WORK = 3_000_000
MATCH_RULES = ("best-pair", "fifo")

#: FunSearch's initial program (and the fallback's rule): the taxi that reaches the pickup first.
SEED_CODE = """def priority(self, v, p):
    taxi = self.taxi[v]
    passenger = self.passenger[p]
    pickup = self.distMatrix[taxi.start_pos][passenger.origin]
    ride = self.distMatrix[passenger.origin][passenger.destination]
    reach = taxi.arrival_time + pickup
    c1 = reach  # when the taxi reaches the pickup (nearest available taxi)
    return 1 * c1
"""
SEED_THOUGHT = "Give each passenger to the taxi that can reach the pickup first."

_DEF_NAME = re.compile(r"^[ \t]*def[ \t]+(priority(?:_v\d{1,3})?)[ \t]*\(", re.MULTILINE)
_THINK = re.compile(r"<(think|thinking|reasoning)>.*?</\1>", re.IGNORECASE | re.DOTALL)
_THINK_CLOSE = re.compile(r"</(think|thinking|reasoning)>", re.IGNORECASE)
_HINT = (
    "Answer with the idea in braces, {like this}, then the code in a ```python block: "
    "`def priority(self, v, p):` returning a number (lower is better)."
)
MAX_THOUGHT_CHARS = 2_000


@dataclass(frozen=True, eq=False)
class PriorityProgram:
    """A checked priority function: its code, the idea (`thought`) it came with, the answer's
    format, repair notes, and the compiled closures the interpreter runs."""

    code: str
    thought: str
    format: str
    notes: tuple[str, ...]
    compiled: CompiledProgram = field(repr=False)
    limits: Limits = PRIORITY_LIMITS

    @property
    def function_name(self) -> str:
        return self.compiled.checked.function.name

    def bind(self, context: ObjectiveContext) -> BoundProgram:
        """Bound to one step: `bound.call(v, p)` is the score of a pair."""
        return self.compiled.bind(context, NumericAlgebra(), self.limits)

    def score(self, context: ObjectiveContext, v: int, p: int) -> float:
        return _as_float(self.bind(context).call(v, p))

    def scores(self, context: ObjectiveContext) -> np.ndarray:
        """Scores of every pair, taxis (rows) by passengers (columns) in the context's order."""
        bound = self.bind(context)
        out = np.empty((len(context.taxis), len(context.passengers)))
        for i, t in enumerate(context.taxis):
            for j, q in enumerate(context.passengers):
                out[i, j] = _as_float(bound.call(t.id, q.id))
        return out


def parse_priority_code(
    code: str, thought: str = "", limits: Limits = PRIORITY_LIMITS, fmt: str = "code"
) -> PriorityProgram:
    """Check already extracted code; raise ObjectiveCodeError (with a Verdict) if refused."""
    m = _DEF_NAME.search(code)
    entry = PRIORITY_ENTRY
    if m is not None and m.group(1) != PRIORITY_NAME:
        entry = replace(PRIORITY_ENTRY, aliases=(m.group(1),))
    checked = check_code(code, limits, entry)
    return PriorityProgram(
        checked.source, thought, fmt, checked.notes, CompiledProgram(checked), limits
    )


def parse_priority(text: str, limits: Limits = PRIORITY_LIMITS) -> PriorityProgram:
    """Extract the thought (first `{...}` outside the code) and the code from a raw answer, then
    check the code; raise ObjectiveCodeError if it is refused."""
    try:
        extracted = extract_answer(text)
    except ObjectiveCodeError as exc:
        v = exc.verdict
        if v.error_kind != "extraction":
            raise
        raise ObjectiveCodeError(
            Verdict.failure(
                "extraction", f"The answer contains no `def priority(self, v, p):`. {_HINT}"
            )
        ) from None
    thought = extract_thought(text, extracted.code)
    try:
        program = parse_priority_code(extracted.code, thought, limits, extracted.format)
    except ObjectiveCodeError as exc:
        raise ObjectiveCodeError(exc.verdict.with_notes(extracted.notes)) from None
    notes = tuple(dict.fromkeys((*extracted.notes, *program.notes)))
    return replace(program, notes=notes)


def extract_thought(text: str, code: str = "") -> str:
    """EoH's idea: the first balanced `{...}` of the prose (reasoning blocks, code fences and the
    code's own lines left out); empty when there is none."""
    if not isinstance(text, str):
        return ""
    text = _THINK.sub("", text[:400_000])
    closes = list(_THINK_CLOSE.finditer(text))
    if closes:
        text = text[closes[-1].end() :]
    code_lines = {ln.strip() for ln in code.split("\n") if ln.strip()}
    prose: list[str] = []
    fenced = False
    for line in text.split("\n"):
        if line.strip().startswith("```"):
            fenced = not fenced
            continue
        if fenced or line.strip() in code_lines:
            continue
        prose.append(line)
    joined = "\n".join(prose)
    start = joined.find("{")
    while start >= 0:
        depth = 0
        for k in range(start, len(joined)):
            c = joined[k]
            if c == "{":
                depth += 1
            elif c == "}":
                depth -= 1
                if depth == 0:
                    inner = " ".join(joined[start + 1 : k].split())
                    if inner:
                        return inner[:MAX_THOUGHT_CHARS]
                    break
        start = joined.find("{", start + 1)
    return ""


def check_priority(text: str, context: ObjectiveContext | None = None) -> Verdict:
    """Extract, check and run `text` on every pair of `context` (default: a small probe step);
    never raises."""
    try:
        program = parse_priority(text)
        program.scores(probe_context() if context is None else context)
    except ObjectiveCodeError as exc:
        return exc.verdict
    return Verdict.success(program.notes)


def _as_float(value: Any) -> float:
    try:
        x = float(value)
    except OverflowError:
        raise ObjectiveCodeError.of("too_large", "the score is too large for a float.") from None
    if x != x or x in (float("inf"), float("-inf")):
        raise ObjectiveCodeError.of("type", "the score must be a finite number.")
    return x


# ------------------------------------------------------------------------------------------------
# the matcher

_ZONE_MATRICES: dict[tuple[tuple[int, ...], bytes], ZoneMatrix] = {}


def _zone_matrix(problem: AssignmentProblem) -> ZoneMatrix:
    """`self.distMatrix` of a city, built once per travel-time matrix."""
    key = (tuple(problem.zone_ids), np.ascontiguousarray(problem.tt).tobytes())
    zm = _ZONE_MATRICES.get(key)
    if zm is None:
        if len(_ZONE_MATRICES) > 16:
            _ZONE_MATRICES.clear()
        zm = ZoneMatrix.from_matrix(problem.tt, problem.zone_ids, cast_int=True)
        _ZONE_MATRICES[key] = zm
    return zm


@dataclass(frozen=True, slots=True)
class MatchSettings:
    """The matcher's rule (`best-pair` or `fifo`) and the interpreter work allowed per step."""

    rule: str = "best-pair"
    max_step_work: int = MAX_STEP_WORK

    def __post_init__(self) -> None:
        if self.rule not in MATCH_RULES:
            raise ValueError(f"rule must be one of {MATCH_RULES}, got {self.rule!r}")
        if self.max_step_work <= 0:
            raise ValueError("max_step_work must be positive")


class _Scorer:
    """Scores pairs of one step, rebinding after a taxi's state changes; counts work."""

    def __init__(
        self, program: PriorityProgram, problem: AssignmentProblem, settings: MatchSettings
    ) -> None:
        z = problem.zone_ids
        self.problem = problem
        self.max_work = settings.max_step_work
        self.zone = [int(s) for s in problem.start]  # zone index of each taxi
        self.taxis = [
            TaxiInfo(int(problem.taxi_ids[k]), int(z[s]), int(problem.available[k]), k)
            for k, s in enumerate(self.zone)
        ]
        self.passengers = tuple(
            PassengerInfo(
                int(problem.passenger_ids[k]),
                int(z[int(problem.origin[k])]),
                int(z[int(problem.destination[k])]),
                int(problem.request[k]),
                k,
            )
            for k in range(problem.n_passengers)
        )
        self.context = ObjectiveContext(tuple(self.taxis), self.passengers, _zone_matrix(problem))
        self.bound = program.bind(self.context)
        self.calls = 0

    def score(self, i: int, j: int) -> float:
        value = self.bound.call(self.taxis[i].id, self.passengers[j].id)
        self.calls += 1
        if self.bound.work > self.max_work:
            raise ObjectiveCodeError.of(
                "too_large",
                f"scoring one step needed more than {self.max_work} loop iterations; the "
                "priority function must be cheap (it runs for every taxi-passenger pair).",
            )
        return _as_float(value)

    def take(self, i: int, j: int) -> None:
        """Taxi i serves passenger j next: it ends at the destination, free at the drop-off."""
        p = self.problem
        o, d = int(p.origin[j]), int(p.destination[j])
        arrive = int(self.taxis[i].arrival_time) + int(p.tt[self.zone[i], o])
        free = max(arrive, int(p.request[j])) + int(p.tt[o, d])
        self.zone[i] = d
        self.taxis[i] = TaxiInfo(self.taxis[i].id, int(p.zone_ids[d]), free, i)
        self.context = replace(self.context, taxis=tuple(self.taxis))
        self.bound.rebind(self.context)


def match(
    program: PriorityProgram, problem: AssignmentProblem, settings: MatchSettings | None = None
) -> tuple[dict[int, tuple[int, ...]], int]:
    """Routes {taxi id: passenger ids in the order taken} of one step, and the number of calls.

    Raises ObjectiveCodeError when the priority function fails on this step.
    """
    settings = MatchSettings() if settings is None else settings
    n_t, n_p = problem.n_taxis, problem.n_passengers
    routes: dict[int, list[int]] = {}
    if n_p == 0 or n_t == 0:
        return {}, 0
    sc = _Scorer(program, problem, settings)
    if settings.rule == "fifo":
        for j in range(n_p):
            row = np.array([sc.score(i, j) for i in range(n_t)])
            i = int(np.argmin(row))  # first minimum: the lowest taxi id
            routes.setdefault(int(problem.taxi_ids[i]), []).append(int(problem.passenger_ids[j]))
            sc.take(i, j)
        return {v: tuple(r) for v, r in routes.items()}, sc.calls
    scores = np.empty((n_p, n_t))  # passenger-major: argmin ties go to the earlier passenger
    for j in range(n_p):
        for i in range(n_t):
            scores[j, i] = sc.score(i, j)
    open_ = np.ones(n_p, dtype=bool)
    for _ in range(n_p):
        masked = np.where(open_[:, None], scores, np.inf)
        flat = int(np.argmin(masked))
        if not np.isfinite(masked.flat[flat]):  # pragma: no cover - scores are finite
            flat = int(np.argmax(open_)) * n_t
        j, i = divmod(flat, n_t)
        routes.setdefault(int(problem.taxi_ids[i]), []).append(int(problem.passenger_ids[j]))
        open_[j] = False
        sc.take(i, j)
        for jj in np.flatnonzero(open_):
            scores[jj, i] = sc.score(i, int(jj))
    return {v: tuple(r) for v, r in routes.items()}, sc.calls


class PriorityPlanner:
    """The planner of a priority function (FunSearch / EoH result): greedy by score, no
    optimiser. A step where the function fails falls back to nearest-taxi greedy; `tally` and
    `failures` record the verdicts (also in each step's `stats`)."""

    def __init__(
        self,
        program: PriorityProgram | str,
        settings: MatchSettings | None = None,
        name: str = "priority",
    ) -> None:
        self.program = parse_priority(program) if isinstance(program, str) else program
        self.settings = MatchSettings() if settings is None else settings
        self.name = name
        self.tally = ErrorTally()
        self.failures: list[tuple[int, Verdict]] = []
        self._fallback = GreedyDispatcher()

    def __repr__(self) -> str:
        return f"PriorityPlanner({self.name!r}, rule={self.settings.rule!r})"

    def plan(self, state: PlanningState) -> Plan:
        problem = AssignmentProblem.from_state(state)
        try:
            routes, calls = match(self.program, problem, self.settings)
        except ObjectiveCodeError as exc:
            self.tally.add(exc.verdict)
            self.failures.append((state.step, exc.verdict))
            plan = self._fallback.plan(state)
            stats = {
                "priority": "fallback",
                "error_kind": exc.verdict.error_kind,
                "verdict": exc.verdict.message,
            }
            return Plan(plan.routes, stats)
        self.tally.add(Verdict.success())
        return Plan(routes, {"priority": "ok", "priority_calls": calls})


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One simulation of a priority function: its fitness (total passenger wait in seconds, as
    every search's; lower is better), whether every step used it (`valid`), the first failure
    and the run itself."""

    fitness: float
    valid: bool
    verdict: Verdict
    result: SimResult | None
    fallback_steps: int = 0


def evaluate(
    program: PriorityProgram,
    scenario: Scenario,
    semantics: Semantics = "paper",
    settings: MatchSettings | None = None,
    interval: int | None = None,
) -> Evaluation:
    """Simulate `scenario` with the program's planner. Invalid (any step fell back) programs keep
    the fallback run's fitness for the record but are discarded by the searches."""
    planner = PriorityPlanner(program, settings)
    result = simulate(scenario, planner, semantics=semantics, interval=interval)
    fitness = float(result.total_wait_s)
    if planner.failures:
        step, first = planner.failures[0]
        verdict = first.with_notes((f"failed at step {step}",))
        return Evaluation(fitness, False, verdict, result, len(planner.failures))
    return Evaluation(fitness, True, Verdict.success(program.notes), result)
