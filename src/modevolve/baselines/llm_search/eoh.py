"""EoH-style search (Liu et al., ICML 2024): a population of thoughts + priority-function code.

An individual is an idea in natural language (the "thought", answered in braces) and its code.
The population (5 in the paper) is initialised with I1 prompts; each of the 10 generations runs
each strategy `offspring_per_strategy` times (default: the population size, as in EoH's code),
adding the valid, new offspring to the population, then keeps the best `population` distinct
individuals (fitness: total wait on the search scenario, seconds; lower is better).

Strategies (EoH's prompts): E1 a totally different algorithm from `parents` selected parents;
E2 a different one motivated by their common backbone; M1 a modified version of one parent; M2
different parameter settings of one parent; M3 a simplified version (optional, EoH's code leaves
it out by default). Parents are drawn by rank: p_i proportional to 1 / (rank_i + N).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from types import MappingProxyType
from typing import Literal, Unpack

import numpy as np

from modevolve.baselines.llm_search.priority import (
    SEED_CODE,
    SEED_THOUGHT,
    parse_priority_code,
)
from modevolve.baselines.llm_search.search import (
    SEARCHES,
    Evaluator,
    Scored,
    SearchProposer,
    SearchRequest,
    SearchResult,
    SearchRun,
    Shown,
    SimOptions,
    canonical,
    data_text,
    problem_text,
)
from modevolve.errors import ModevolveError
from modevolve.scenarios import Scenario

EOH_STRATEGIES = ("E1", "E2", "M1", "M2", "M3")
SYSTEM = "You are an expert in the domain of ride-hailing dispatch heuristics."
_FORMAT = (
    "First, describe your new algorithm and main steps in one sentence. The description must be "
    "inside a brace. Next, implement it in Python as a function named priority. This function "
    "should accept 3 inputs: 'self', 'v', 'p'. The function should return 1 output: 'score'. "
    "'v' is a taxi id and 'p' a passenger id; 'score' is a number, the pair with the lowest "
    "score is matched first. Do not give additional explanations."
)


@dataclass(frozen=True, slots=True)
class EoHSettings:
    """Population size and generations (the paper: 5 and 10), strategies, offspring per
    strategy and generation (None: the population size), parents of E1/E2 (EoH's m = 2)."""

    population: int = 5
    generations: int = 10
    strategies: tuple[str, ...] = ("E1", "E2", "M1", "M2")
    offspring_per_strategy: int | None = None
    parents: int = 2
    init_attempts: int = 2

    def __post_init__(self) -> None:
        if self.population < 1 or self.generations < 0 or self.parents < 1:
            raise ModevolveError("EoH: population >= 1, generations >= 0, parents >= 1")
        bad = [s for s in self.strategies if s not in EOH_STRATEGIES]
        if bad or not self.strategies:
            raise ModevolveError(f"EoH: strategies must be among {EOH_STRATEGIES}, got {bad}")
        if self.offspring_per_strategy is not None and self.offspring_per_strategy < 1:
            raise ModevolveError("EoH: offspring_per_strategy must be >= 1")
        if self.init_attempts < 1:
            raise ModevolveError("EoH: init_attempts must be >= 1")

    @property
    def offspring(self) -> int:
        return (
            self.population if self.offspring_per_strategy is None else self.offspring_per_strategy
        )

    @property
    def queries(self) -> int:
        """Queries of a run whose initialisation succeeds at once."""
        return self.population + self.generations * len(self.strategies) * self.offspring


#: An individual: a thought, its code (in `program`), its fitness and the sample it was born at.
Individual = Scored


def _algorithm(ind: Shown, header: str) -> str:
    thought = ind.thought or "(no description)"
    return f"{header} {thought}\nCode:\n```python\n{ind.code.rstrip()}\n```"


def eoh_prompt(
    scenario: Scenario, strategy: str, parents: tuple[Shown, ...], step_s: int = 300
) -> list[dict[str, str]]:
    """The messages of one EoH strategy (I1, E1, E2, M1, M2, M3)."""
    task = problem_text(scenario, step_s) + "\n\n" + data_text()
    if strategy == "I1":
        body = f"{task}\n\n{_FORMAT}"
    elif strategy in ("E1", "E2"):
        shown = "\n\n".join(
            _algorithm(p, f"No.{i} algorithm and the corresponding code are:\n")
            for i, p in enumerate(parents, 1)
        )
        head = f"{task}\n\nI have {len(parents)} existing algorithms with their codes as follows:"
        if strategy == "E1":
            ask = (
                "Please help me create a new algorithm that has a totally different form from "
                "the given ones."
            )
        else:
            ask = (
                "Please help me create a new algorithm that has a totally different form from "
                "the given ones but can be motivated from them. Firstly, identify the common "
                "backbone idea in the provided algorithms. Secondly, based on the backbone idea "
                "describe your new algorithm in one sentence. The description must be inside a "
                "brace. Thirdly, implement it."
            )
        body = f"{head}\n\n{shown}\n\n{ask}\n{_FORMAT}"
    elif strategy in ("M1", "M2", "M3"):
        one = _algorithm(parents[0], "Algorithm description:")
        if strategy == "M1":
            head = f"{task}\n\nI have one algorithm with its code as follows.\n{one}"
            ask = (
                "Please assist me in creating a new algorithm that has a different form but can "
                "be a modified version of the algorithm provided."
            )
        elif strategy == "M2":
            head = f"{task}\n\nI have one algorithm with its code as follows.\n{one}"
            ask = (
                "Please identify the main algorithm parameters and assist me in creating a new "
                "algorithm that has a different parameter settings of the score function provided."
            )
        else:
            head = (
                f"{task}\n\nFirst, you need to identify the main components in the function "
                "below. Next, analyze whether any of these components can be overfit to the "
                "in-distribution instances. Then, based on your analysis, simplify the components "
                f"to enhance the generalization to potential out-of-distribution instances.\n{one}"
            )
            ask = (
                "Finally, provide the revised code, keeping the function name, inputs, and outputs."
            )
        body = f"{head}\n\n{ask}\n{_FORMAT}"
    else:
        raise ValueError(f"unknown EoH strategy {strategy!r}")
    return [{"role": "system", "content": SYSTEM}, {"role": "user", "content": body}]


def select_parents(
    population: list[Individual], k: int, rng: np.random.Generator
) -> tuple[Individual, ...]:
    """k distinct individuals, drawn with probability proportional to 1 / (rank + N)."""
    ranked = sorted(population, key=lambda i: (i.fitness, i.sample))
    n = len(ranked)
    weights = np.array([1.0 / (r + 1 + n) for r in range(n)])
    k = min(k, n)
    idx = rng.choice(n, size=k, replace=False, p=weights / weights.sum())
    return tuple(ranked[int(i)] for i in sorted(idx))


def manage(population: list[Individual], size: int) -> list[Individual]:
    """The best `size` distinct individuals (EoH's population management)."""
    seen: set[str] = set()
    out: list[Individual] = []
    for ind in sorted(population, key=lambda i: (i.fitness, i.sample)):
        if ind.key in seen:
            continue
        seen.add(ind.key)
        out.append(ind)
    return out[:size]


def eoh(
    scenario: Scenario,
    proposer: SearchProposer,
    *,
    seed: int = 0,
    settings: EoHSettings | None = None,
    evaluator: Evaluator | None = None,
    budgeted: bool = False,
    **sim: Unpack[SimOptions],
) -> SearchResult:
    """Run EoH on `scenario`; the result's `best` is the lowest-total-wait individual.
    `evaluator` scores the individuals instead (`sets.SetEvaluator`: on a training set, with a
    budget); `budgeted`: generations go on until its budget is spent (`settings.generations`
    is then no limit), the initialisation keeping one candidate's cost for the seed program."""
    settings = EoHSettings() if settings is None else settings
    run = SearchRun("eoh", proposer, seed, evaluator or Evaluator(scenario, **sim))
    rng = run.rng
    evaluate = run.evaluate
    population: list[Individual] = []
    counter = 0

    def query(strategy: str, parents: tuple[Individual, ...], generation: int) -> None:
        nonlocal counter
        shown = tuple(p.shown() for p in parents)
        req = SearchRequest(
            eoh_prompt(scenario, strategy, shown, evaluate.step_s),
            "eoh",
            strategy,
            shown,
            counter,
            seed,
        )
        answer, ev = run.query(req, generation=generation, island=None)
        if answer.program is not None and ev is not None:
            key = canonical(answer.program.code)
            if ev.valid and all(ind.key != key for ind in population):
                population.append(Individual(answer.program, ev.fitness, counter))
        counter += 1

    for _ in range(settings.population * settings.init_attempts):
        if len(population) >= settings.population or run.stopped(reserve=not population):
            break
        query("I1", (), 0)
    if len(population) < min(2, settings.population) and not (budgeted and population):
        seed_program = parse_priority_code(SEED_CODE, SEED_THOUGHT)
        ev, _ = evaluate(seed_program)
        population.append(Individual(seed_program, ev.fitness, -1))
    population = manage(population, settings.population)
    run.history.append(population[0].fitness)
    gen = 0
    while (budgeted or gen < settings.generations) and not run.stopped():
        gen += 1
        for strategy in settings.strategies:
            k = settings.parents if strategy in ("E1", "E2") else 1
            for _ in range(settings.offspring):
                if run.stopped():
                    break
                query(strategy, select_parents(population, k, rng), gen)
        population = manage(population, settings.population)
        run.history.append(population[0].fitness)
    best = population[0]
    return run.result(
        best.program,
        best.fitness,
        {**asdict(settings), "strategies": list(settings.strategies)},
        {"population_fitness": [evaluate.minutes(i.fitness) for i in population]},
    )


class EoH:
    """EoH as a `SearchMethod`: `population` (default 5) x `iterations` generations (default
    10); a number of samples does not apply."""

    name = "eoh"
    salt = 0xE0
    strategies: Mapping[str, int] = MappingProxyType(
        {"I1": 1, "E1": 2, "E2": 3, "M1": 4, "M2": 5, "M3": 6}
    )
    answer: Literal["function", "thought"] = "thought"
    takes_sets = True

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
    ) -> SearchResult:
        """With a budgeted `evaluator`, generations go on until its budget is spent."""
        settings = EoHSettings(population=population or 5, generations=iterations or 10)
        budgeted = evaluator is not None and evaluator.budget is not None
        return eoh(
            scenario,
            proposer,
            seed=seed,
            settings=settings,
            evaluator=evaluator,
            budgeted=budgeted,
            **sim,
        )


SEARCHES.register(EoH())
