"""FunSearch and EoH on instance sets (`modevolve.instance_sets`): search on a training set at a
budget, pick the returned priority function on a validation set, score it on a test set.

Fitness is the mean over the training instances of each instance's mean wait, the same instances
for every candidate (common random numbers: the priority matcher breaks ties deterministically,
so the instances are the only draw). The budget unit is one simulation of one training instance:
a candidate scored on K instances costs K, a program already scored costs nothing (a cache by
code), and the search stops before the candidate that would overspend, so it spends K x
`affordable(N, K)` (exactly N when K divides N). LLM calls are counted beside it and capped at
`QUERIES_PER_CANDIDATE` per affordable candidate (an answer that repeats a scored program costs
a call, no simulation). Validation ranks the `VALIDATE_TOP` best distinct training candidates
(without a validation set the search's own best is returned); the test set is scored once, for
the report, never for a choice. Validation and test simulations are counted apart from N.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from modevolve.baselines.llm_search.priority import (
    Evaluation,
    MatchSettings,
    PriorityPlanner,
    PriorityProgram,
    evaluate,
)
from modevolve.baselines.llm_search.search import Evaluator, SearchResult, canonical
from modevolve.errors import ModevolveError
from modevolve.instance_sets import VALIDATE_TOP, affordable, held_out_summary
from modevolve.objective_code import Verdict
from modevolve.scenarios import Scenario
from modevolve.sim import Semantics

#: LLM calls allowed per candidate the budget affords (EoH at the paper's settings asks 205
#: queries for 55 evaluations).
QUERIES_PER_CANDIDATE = 4


@dataclass(frozen=True)
class SetTask:
    """What a search on instance sets gets: the scenarios of each set (each carries its scenario
    seed) and the budget (None: the search's own sample or generation count, no limit)."""

    train: tuple[Scenario, ...]
    validate: tuple[Scenario, ...] = ()
    test: tuple[Scenario, ...] = ()
    budget: int | None = None

    def __post_init__(self) -> None:
        if not self.train:
            raise ModevolveError("a search on instance sets needs at least one training instance")
        if self.budget is not None:
            affordable(self.budget, len(self.train))  # the error when it cannot pay for one

    def to_dict(self) -> dict[str, Any]:
        return {
            "train": [s.seed for s in self.train],
            "validate": [s.seed for s in self.validate],
            "test": [s.seed for s in self.test],
            "budget": self.budget,
        }


@dataclass(frozen=True)
class Scored:
    """A program scored on every training instance: its per-instance mean waits (min)."""

    program: PriorityProgram
    waits: tuple[float, ...]
    order: int

    @property
    def mean(self) -> float:
        return statistics.fmean(self.waits)


class SetEvaluator(Evaluator):
    """Scores programs on the training instances (fitness: the mean of the instances' mean
    waits, in seconds, so `minutes` divides by 60), counts simulations against the budget and
    keeps every valid program for validation."""

    def __init__(
        self,
        task: SetTask,
        semantics: Semantics = "paper",
        match: MatchSettings | None = None,
        interval: int | None = None,
    ) -> None:
        super().__init__(task.train[0], semantics, match, interval)
        self.task = task
        self.n_passengers = 1
        self.cost = len(task.train)
        self.budget = task.budget
        self.query_cap = (
            None
            if task.budget is None
            else QUERIES_PER_CANDIDATE * affordable(task.budget, self.cost)
        )
        self.scored: dict[str, Scored] = {}

    def stopped(self, queries: int, reserve: int = 0) -> bool:
        if self.budget is None:
            return False
        if self.query_cap is not None and queries >= self.query_cap:
            return True
        return self.evaluations + self.cost * (1 + reserve) > self.budget

    def __call__(self, program: PriorityProgram) -> tuple[Evaluation, bool]:
        key = canonical(program.code)
        hit = self.cache.get(key)
        if hit is not None:
            return hit, True
        runs = [
            evaluate(program, sc, self.semantics, self.match, self.interval)
            for sc in self.task.train
        ]
        self.evaluations += len(runs)
        waits = tuple(float(r.result.mean_wait_min) for r in runs if r.result is not None)
        fitness = statistics.fmean(60.0 * w for w in waits)
        bad = next((r for r in runs if not r.valid), None)
        if bad is None:
            ev = Evaluation(fitness, True, Verdict.success(program.notes), None)
            self.scored[key] = Scored(program, waits, len(self.scored))
        else:
            ev = Evaluation(fitness, False, bad.verdict, None, bad.fallback_steps)
        self.cache[key] = ev
        return ev, False


def set_waits(
    program: PriorityProgram,
    scenarios: Sequence[Scenario],
    semantics: Semantics,
    match: MatchSettings | None,
    interval: int | None,
) -> tuple[float, ...]:
    """The program's mean wait (min) on each scenario (a failing step falls back, as in use)."""
    return tuple(
        float(r.result.mean_wait_min)
        for sc in scenarios
        if (r := evaluate(program, sc, semantics, match, interval)).result is not None
    )


@dataclass(frozen=True, eq=False)
class SetSearchResult:
    """A search on instance sets: the search itself (its `best` is the best training score),
    the returned program (`best`: chosen on the validation set) and its mean waits (min) per
    training, validation and test instance, the simulations spent (`evaluations`: training,
    within the budget; validation and test apart) and the LLM calls and tokens."""

    search: SearchResult
    task: SetTask
    best: PriorityProgram
    train_waits: tuple[float, ...]
    validate_waits: tuple[float, ...] = ()
    test_waits: tuple[float, ...] = ()
    candidates: tuple[dict[str, Any], ...] = field(default_factory=tuple)

    @property
    def proposer(self) -> str:
        return self.search.proposer

    @property
    def samples(self) -> tuple[Any, ...]:
        return self.search.samples

    @property
    def best_fitness(self) -> float:
        """The returned program's mean wait (min) over the training instances."""
        return statistics.fmean(self.train_waits)

    @property
    def evaluations(self) -> int:
        return self.search.evaluations

    @property
    def llm_calls(self) -> int:
        return len(self.search.samples)

    def planner(self, settings: MatchSettings | None = None) -> PriorityPlanner:
        return PriorityPlanner(self.best, settings, name=self.search.method)

    def held_out(self) -> dict[str, Any]:
        """The shared summary keys (`instance_sets.HELD_OUT_KEYS`)."""
        seeds = [int(s.seed) if s.seed is not None else -1 for s in self.task.test]
        return held_out_summary(
            train=self.train_waits,
            validate=self.validate_waits,
            test=dict(zip(seeds, self.test_waits, strict=True)),
            evaluations=self.evaluations,
            llm_calls=self.llm_calls,
        )

    def summary(self) -> dict[str, Any]:
        """The search's summary with the returned program, the sets and their scores."""
        out = self.search.summary()
        out.update(
            best_fitness_min=self.best_fitness,
            best_thought=self.best.thought,
            best_code=self.best.code,
            sets=self.task.to_dict(),
            budget=self.task.budget,
            validation_simulations=len(self.candidates) * len(self.task.validate),
            test_simulations=len(self.test_waits),
            prompt_tokens=sum(s.prompt_tokens for s in self.search.samples),
            completion_tokens=sum(s.completion_tokens for s in self.search.samples),
            validated=list(self.candidates),
            **self.held_out(),
        )
        return out


def finish(search: SearchResult, evaluator: SetEvaluator) -> SetSearchResult:
    """Validate the best training candidates, score the returned one on the test set."""
    task = evaluator.task
    how = (evaluator.semantics, evaluator.match, evaluator.interval)
    best = search.best
    candidates: list[dict[str, Any]] = []
    validate: tuple[float, ...] = ()
    if task.validate:
        ranked = sorted(evaluator.scored.values(), key=lambda s: (s.mean, s.order))
        scored = []
        for c in ranked[:VALIDATE_TOP]:
            waits = set_waits(c.program, task.validate, *how)
            scored.append((statistics.fmean(waits), c.mean, c.order, c, waits))
            candidates.append(
                {
                    "train_mean_wait_min": c.mean,
                    "validate_mean_wait_min": statistics.fmean(waits),
                    "thought": c.program.thought,
                }
            )
        _, _, _, chosen, validate = min(scored, key=lambda t: t[:3])
        best = chosen.program
    key = canonical(best.code)
    own = evaluator.scored.get(key)
    train = own.waits if own is not None else set_waits(best, task.train, *how)
    test = set_waits(best, task.test, *how) if task.test else ()
    return SetSearchResult(search, task, best, train, validate, test, tuple(candidates))
