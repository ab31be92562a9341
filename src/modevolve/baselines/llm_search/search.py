"""What FunSearch, EoH and the next search share: the `SearchMethod` protocol and its registry
(`SEARCHES`), the query a proposer answers, the LLM proposer for it, the problem text of the
prompts, sample records, the evaluation cache and the search result."""

from __future__ import annotations

import re
import time
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol, TypedDict

import numpy as np

from modevolve.baselines.llm_search.priority import (
    PRIORITY_NAME,
    Evaluation,
    MatchSettings,
    PriorityPlanner,
    PriorityProgram,
    evaluate,
    parse_priority,
)
from modevolve.errors import STOP_KINDS, ModevolveError
from modevolve.named_registry import NamedRegistry
from modevolve.objective_code import ErrorTally, ObjectiveCodeError, Verdict
from modevolve.proposers.base import Proposal, Proposer, check_counters
from modevolve.proposers.llm import LLMAdapter
from modevolve.scenarios import Scenario
from modevolve.sim import Semantics, SimSettings

_DEF_LINE = re.compile(r"^([ \t]*def[ \t]+)priority(?:_v\d{1,3})?([ \t]*\()", re.MULTILINE)


@dataclass(frozen=True, slots=True)
class Shown:
    """A program shown in a prompt: its code, its idea (EoH) and its fitness (total wait, s)."""

    code: str
    thought: str = ""
    fitness: float | None = None


@dataclass(frozen=True, eq=False)
class Scored:
    """A program a search keeps (FunSearch's database entry, EoH's individual): its fitness (total
    wait on the search scenario, s; lower is better) and the sample that found it (-1: the seed
    program)."""

    program: PriorityProgram
    fitness: float
    sample: int

    @property
    def key(self) -> str:
        return canonical(self.program.code)

    def shown(self) -> Shown:
        return Shown(self.program.code, self.program.thought, self.fitness)


class SimOptions(TypedDict, total=False):
    """How a search simulates its programs: the semantics, the matching and the step length."""

    semantics: Semantics
    match: MatchSettings | None
    interval: int | None


class SearchMethod(Protocol):
    """A search over priority functions (FunSearch, EoH, the next one): one object, registered
    with `register_search` (`modevolve.baselines.llm_search.factory`), which also makes it a
    method of `modevolve simulate` and of the suites.

    `name` names it in queries, records and the method registry; `salt` salts its generator's
    seed (`SearchRun.rng`); `strategies` are the strategies its queries use, each with its
    number in a query's key (it seeds a proposer's generator: keep the numbers unique across
    searches); `answer` is the format its prompts ask for (``function``: a `priority_vN`
    function in a code block, as FunSearch; ``thought``: the idea in braces, then the code, as
    EoH), which the offline proposer writes. `run` searches on `scenario` with `proposer` and a
    budget (population x iterations, or a number of samples; None: its own default)."""

    name: str
    salt: int
    strategies: Mapping[str, int]
    answer: Literal["function", "thought"]

    def run(
        self,
        scenario: Scenario,
        proposer: SearchProposer,
        *,
        seed: int,
        population: int | None,
        iterations: int | None,
        samples: int | None,
        sim: SimOptions,
    ) -> SearchResult: ...


class SetSearchMethod(SearchMethod, Protocol):
    """A search that also runs on instance sets (`modevolve.baselines.llm_search.sets`):
    `takes_sets` is True and `run` takes the `evaluator` that scores its programs on the
    training set within a budget (None: on `scenario`, as `SearchMethod.run`)."""

    takes_sets: bool

    def run(
        self,
        scenario: Scenario,
        proposer: SearchProposer,
        *,
        seed: int,
        population: int | None,
        iterations: int | None,
        samples: int | None,
        sim: SimOptions,
        evaluator: Evaluator | None = None,
    ) -> SearchResult: ...


class SearchRegistry(NamedRegistry[SearchMethod]):
    """The searches by name, in registration order."""

    def __init__(self) -> None:
        super().__init__("LLM search", ModevolveError)

    def get_search(self, name: str) -> SearchMethod:
        """The search `name`, or `ModevolveError` listing the registered ones."""
        return self.lookup(name)


#: Every search (the package's register themselves in funsearch.py and eoh.py).
SEARCHES = SearchRegistry()
get_search = SEARCHES.get_search


@dataclass(frozen=True, eq=False)
class SearchRequest:
    """One query of a search: the chat `messages`, the `strategy` that wrote them, the programs
    they show (`parents`, in prompt order), the function name asked for (`target`), the query's
    number in the run (`sample`: distinct draws of the same prompt stay distinct in LLM caches)
    and the run's seed."""

    messages: list[dict[str, str]]
    method: str
    strategy: str
    parents: tuple[Shown, ...]
    sample: int
    rng_seed: int = 0
    target: str = PRIORITY_NAME

    def __post_init__(self) -> None:
        if self.method not in SEARCHES:
            raise ValueError(f"method must be one of {tuple(SEARCHES)}, got {self.method!r}")
        strategies = SEARCHES[self.method].strategies
        if self.strategy not in strategies:
            raise ValueError(f"strategy must be one of {tuple(strategies)}, got {self.strategy!r}")
        check_counters(self, "sample", "rng_seed")

    @property
    def where(self) -> str:
        return f"{self.method} {self.strategy} #{self.sample}"

    @property
    def key(self) -> list[int]:
        """Integers identifying the query (for seeding a proposer's generator)."""
        parents = zlib.crc32("\n\0".join(p.code for p in self.parents).encode())
        strategy = SEARCHES[self.method].strategies[self.strategy]
        return [self.rng_seed, self.sample, strategy, parents]


#: A FunSearch/EoH proposer: the one `Proposer` protocol, asked with `SearchRequest`s.
SearchProposer = Proposer[SearchRequest]


class LLMSearchProposer(LLMAdapter[SearchRequest]):
    """Sends a query's messages to an `LLMClient` (`complete(messages, sample=...)`).

    An ordinary `LLMError` (an endpoint that went down included) becomes a `Proposal` with
    `error` set (the sample is lost, the search goes on); the other `RunStopped` kinds (budget,
    cache miss) are re-raised so the caller stops cleanly.
    """

    stops_on = STOP_KINDS - {"endpoint_down"}


# ------------------------------------------------------------------------------------------------
# prompt text shared by both methods


def minutes(total_wait_s: float, n_passengers: int) -> float:
    """A total wait (s) as the mean wait per passenger (min), for reports. Every passenger of a
    run is served (`sim.invariants`), so the count is the scenario's for every program of a
    search and both units rank programs alike; the division matches the simulation's
    `mean_wait_min` to the bit (a float sum of integer waits is exact)."""
    return total_wait_s / n_passengers / 60.0 if n_passengers else 0.0


def problem_text(scenario: Scenario, step_s: int = 300) -> str:
    """The task: what the priority function decides, on which data, to minimise what."""
    city = scenario.city
    tt = city.tt
    off = tt[~np.eye(len(city.zone_ids), dtype=bool)]
    return (
        f"We dispatch {len(scenario.vehicles)} taxis to {len(scenario.requests)} passenger "
        f"requests arriving over {scenario.horizon} s in {city.name} ({len(city.zone_ids)} "
        f"zones; travel times between zones {int(off.min())}-{int(off.max())} s, mean "
        f"{off.mean():.0f} s). Every {step_s} s a decision step matches the step's passengers to "
        "taxis. A function `priority(self, v, p)` scores every (taxi v, passenger p) pair; "
        "the pair with the LOWEST score is matched first, greedily, without any optimiser. The "
        "matched taxi then stands at the passenger's destination, available at the drop-off, "
        "and its scores for the remaining passengers are recomputed (a taxi can take several "
        "passengers in a step, in the order it takes them). The goal is to minimise the mean "
        "passenger waiting time (pickup time minus request time) while keeping the taxis "
        "balanced and efficiently used."
    )


def data_text() -> str:
    """The blueprint names a priority function may read, and the rules it must follow."""
    return (
        "Inside the function (all times in seconds, zones are ids):\n"
        "- `self.taxi[v].start_pos`: the zone where taxi v becomes free; "
        "`self.taxi[v].arrival_time`: when it becomes free there;\n"
        "- `self.passenger[p].origin`, `self.passenger[p].destination`: zones; "
        "`self.passenger[p].arrTime`: the request time;\n"
        "- `self.distMatrix[o][d]`: travel time from zone o to zone d; `self.M`: a large "
        "constant;\n"
        "- `self.taxi` and `self.passenger` map ids to records (all taxis and all passengers of "
        "the step).\n"
        "Rules: plain Python only: assignments, `for` loops over these tables or `range`, `if`, "
        "arithmetic, comparisons, `min`/`max`/`abs`/`sum`/`len`, `math.*`. No other imports, "
        "no `while`, no classes or nested functions, no file or network access. The function is "
        "called for every pair, so keep it cheap. Return one finite number: lower is better."
    )


def rename(code: str, name: str) -> str:
    """The code with its `def priority...(` line naming `name` instead (text only)."""
    return _DEF_LINE.sub(lambda m: f"{m.group(1)}{name}{m.group(2)}", code, count=1)


def canonical(code: str) -> str:
    """The code as the database and the caches key it: function named `priority`, stripped."""
    return rename(code, PRIORITY_NAME).strip() + "\n"


# ------------------------------------------------------------------------------------------------
# records and results


@dataclass(frozen=True, slots=True)
class SampleRecord:
    """One query of a search and what became of its answer.

    `fitness` is the total wait (s) of the simulation (None when the answer was refused or no
    answer came), `parents` the shown programs' fitnesses; `valid` is False when it was refused
    or failed at some step (then it is not kept); `duplicate` marks a program already evaluated
    (its cached fitness is reused). `to_dict` reports fitnesses as mean waits in minutes over the
    scenario's `n_passengers`.
    """

    index: int
    method: str
    strategy: str
    generation: int
    island: int | None
    parents: tuple[float | None, ...]
    text: str
    code: str
    thought: str
    fitness: float | None
    valid: bool
    verdict: Verdict
    error: str | None = None
    duplicate: bool = False
    prompt_tokens: int = 0
    completion_tokens: int = 0
    n_passengers: int = 1

    def to_dict(self) -> dict[str, Any]:
        n = self.n_passengers
        return {
            "index": self.index,
            "method": self.method,
            "strategy": self.strategy,
            "generation": self.generation,
            "island": self.island,
            "parents": [None if f is None else minutes(f, n) for f in self.parents],
            "fitness": None if self.fitness is None else minutes(self.fitness, n),
            "valid": self.valid,
            "duplicate": self.duplicate,
            "error": self.error,
            "verdict": self.verdict.to_dict(),
            "thought": self.thought,
            "code": self.code,
            "text": self.text,
            "prompt_tokens": self.prompt_tokens,
            "completion_tokens": self.completion_tokens,
        }


@dataclass(frozen=True, eq=False)
class SearchResult:
    """A finished search: the best program and its fitness on the search scenario (total wait,
    s: `best_wait_s`; the best after each step: `history_s`), every sample, the verdict tally,
    and costs. `best_fitness` and `history` are the same as mean waits in minutes, for people."""

    method: str
    proposer: str
    scenario: str
    seed: int
    best: PriorityProgram
    best_wait_s: float
    samples: tuple[SampleRecord, ...]
    tally: ErrorTally
    evaluations: int
    wall_s: float
    history_s: tuple[float, ...] = ()
    settings: Mapping[str, Any] = field(default_factory=dict)
    n_passengers: int = 1

    @property
    def best_fitness(self) -> float:
        """The best program's mean wait (min) on the search scenario."""
        return minutes(self.best_wait_s, self.n_passengers)

    @property
    def history(self) -> tuple[float, ...]:
        """The best mean wait (min) after each generation (EoH) or sample (FunSearch)."""
        return tuple(minutes(f, self.n_passengers) for f in self.history_s)

    def planner(self, settings: MatchSettings | None = None) -> PriorityPlanner:
        return PriorityPlanner(self.best, settings, name=self.method)

    def summary(self) -> dict[str, Any]:
        return {
            **{name: getattr(self, name) for name in ("method", "proposer", "scenario", "seed")},
            "best_fitness_min": self.best_fitness,
            "best_thought": self.best.thought,
            "best_code": self.best.code,
            "samples": len(self.samples),
            "valid_samples": sum(s.valid for s in self.samples),
            "evaluations": self.evaluations,
            "error_rate": self.tally.rate(),
            "errors": self.tally.as_row(),
            "history_min": list(self.history),
            "wall_s": self.wall_s,
            "settings": dict(self.settings),
        }


class Evaluator:
    """Simulates programs on the search scenario, once per distinct code (a cache by text)."""

    def __init__(
        self,
        scenario: Scenario,
        semantics: Semantics = "paper",
        match: MatchSettings | None = None,
        interval: int | None = None,
    ) -> None:
        self.scenario = scenario
        self.semantics = semantics
        self.match = match
        self.interval = interval
        self.step_s = SimSettings(semantics, interval).step_s
        self.n_passengers = len(scenario.requests)
        self.cache: dict[str, Evaluation] = {}
        self.evaluations = 0
        #: Simulations the search may spend and LLM calls it may make (None: no limit).
        self.budget: int | None = None
        self.query_cap: int | None = None

    def minutes(self, total_wait_s: float) -> float:
        """A fitness as the mean wait (min) on the search scenario."""
        return minutes(total_wait_s, self.n_passengers)

    def stopped(self, queries: int, reserve: int = 0) -> bool:
        """Whether the search must stop before its next query (`queries` asked so far; keeping
        `reserve` candidates' cost in hand): never without a budget (`sets.SetEvaluator` has
        one)."""
        return False

    def __call__(self, program: PriorityProgram) -> tuple[Evaluation, bool]:
        """(evaluation, whether it came from the cache)."""
        key = canonical(program.code)
        hit = self.cache.get(key)
        if hit is not None:
            return hit, True
        ev = evaluate(program, self.scenario, self.semantics, self.match, self.interval)
        ev = Evaluation(ev.fitness, ev.valid, ev.verdict, None, ev.fallback_steps)  # drop the run
        self.cache[key] = ev
        self.evaluations += 1
        return ev, False


@dataclass(frozen=True, slots=True)
class Answer:
    """A proposal turned into a program (or the reason it was not)."""

    program: PriorityProgram | None
    verdict: Verdict
    proposal: Proposal


def read_answer(proposal: Proposal, tally: ErrorTally) -> Answer:
    """Extract and check a proposal's text (counted in `tally`)."""
    if not proposal.ok:
        verdict = Verdict.failure("extraction", f"no answer: {proposal.error}")
        tally.add(verdict)
        return Answer(None, verdict, proposal)
    try:
        program = parse_priority(proposal.text)
    except ObjectiveCodeError as exc:
        tally.add(exc.verdict)
        return Answer(None, exc.verdict, proposal)
    return Answer(program, Verdict.success(program.notes), proposal)


def record(
    req: SearchRequest,
    answer: Answer,
    evaluation: Evaluation | None,
    *,
    duplicate: bool,
    tally: ErrorTally,
    generation: int,
    island: int | None,
    n_passengers: int = 1,
) -> SampleRecord:
    """The record of one sample (index, method, strategy and parents from `req`); a program that
    failed at a step is counted in `tally` too."""
    program = answer.program
    verdict = answer.verdict
    valid = False
    fitness = None
    if program is not None and evaluation is not None:
        fitness = evaluation.fitness if evaluation.valid else None
        valid = evaluation.valid
        verdict = evaluation.verdict
        tally.add(verdict)
    return SampleRecord(
        index=req.sample,
        method=req.method,
        strategy=req.strategy,
        generation=generation,
        island=island,
        parents=tuple(p.fitness for p in req.parents),
        text=answer.proposal.text,
        code=program.code if program is not None else "",
        thought=program.thought if program is not None else "",
        fitness=fitness,
        valid=valid,
        verdict=verdict,
        error=answer.proposal.error,
        duplicate=duplicate,
        prompt_tokens=answer.proposal.prompt_tokens,
        completion_tokens=answer.proposal.completion_tokens,
        n_passengers=n_passengers,
    )


def run_query(
    req: SearchRequest,
    proposer: SearchProposer,
    evaluate: Evaluator,
    tally: ErrorTally,
    *,
    generation: int,
    island: int | None,
) -> tuple[Answer, Evaluation | None, SampleRecord]:
    """Ask `proposer`, read and evaluate its answer; the answer, its evaluation (None when it
    was refused) and the sample's record."""
    answer = read_answer(proposer.propose(req), tally)
    ev, dup = (None, False)
    if answer.program is not None:
        ev, dup = evaluate(answer.program)
    rec = record(
        req,
        answer,
        ev,
        duplicate=dup,
        tally=tally,
        generation=generation,
        island=island,
        n_passengers=evaluate.n_passengers,
    )
    return answer, ev, rec


class SearchRun:
    """One search in progress (FunSearch, EoH...): its generator (from the seed and the search's
    salt), evaluator, verdict tally, sample records, best fitness after each step (`history`,
    total wait in s) and wall clock; `result` ends it."""

    def __init__(
        self, method: str, proposer: SearchProposer, seed: int, evaluate: Evaluator
    ) -> None:
        self.method = method
        self.proposer = proposer
        self.seed = seed
        salt = SEARCHES[method].salt
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, salt]))
        self.evaluate = evaluate
        self.tally = ErrorTally()
        self.records: list[SampleRecord] = []
        self.history: list[float] = []
        self.t0 = time.perf_counter()

    def query(
        self, req: SearchRequest, *, generation: int, island: int | None
    ) -> tuple[Answer, Evaluation | None]:
        """Ask, read and evaluate one query (see `run_query`); its record is kept."""
        answer, ev, rec = run_query(
            req, self.proposer, self.evaluate, self.tally, generation=generation, island=island
        )
        self.records.append(rec)
        return answer, ev

    def stopped(self, reserve: int = 0) -> bool:
        """The evaluator's budget is spent (`Evaluator.stopped`; never without a budget)."""
        return self.evaluate.stopped(len(self.records), reserve)

    def result(
        self,
        best: PriorityProgram,
        best_wait_s: float,
        settings: Mapping[str, Any],
        extra: Mapping[str, Any],
    ) -> SearchResult:
        """The finished search; its settings are `settings`, the simulation's, then `extra`."""
        return SearchResult(
            method=self.method,
            proposer=self.proposer.label,
            scenario=self.evaluate.scenario.label,
            seed=self.seed,
            best=best,
            best_wait_s=best_wait_s,
            n_passengers=self.evaluate.n_passengers,
            samples=tuple(self.records),
            tally=self.tally,
            evaluations=self.evaluate.evaluations,
            wall_s=time.perf_counter() - self.t0,
            history_s=tuple(self.history),
            settings={
                **settings,
                "semantics": self.evaluate.semantics,
                "interval": self.evaluate.step_s,
                **extra,
            },
        )
