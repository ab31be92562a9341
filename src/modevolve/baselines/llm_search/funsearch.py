"""FunSearch-style search (Romera-Paredes et al., 2024) over priority functions.

A programs database of `islands`; each keeps its best `island_capacity` programs with their
scores (total wait on the search scenario, seconds; lower is better). All islands start from the
seed program (nearest available taxi; its evaluation is not a sample). Each sample picks an island
at random and shows its best `shots` programs in a best-shot prompt, sorted worst to best as
`priority_v0`, `priority_v1`, ..., then asks for the next version; the answer is extracted,
checked, simulated on the scenario and, when valid (no step fell back), registered on that island.
Every `reset_period` samples the worse half of the islands (best score, ties broken by a seeded
jitter) is emptied and refounded with the best program of a random surviving island. The paper
samples 20 programs per scenario; the result is the best program found.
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
    SimOptions,
    canonical,
    data_text,
    minutes,
    problem_text,
    rename,
)
from modevolve.errors import ModevolveError
from modevolve.scenarios import Scenario

SYSTEM = (
    "You are an expert in algorithm design for ride-hailing dispatch. You improve Python "
    "priority functions. Answer with one ```python block holding the requested function only."
)


@dataclass(frozen=True, slots=True)
class FunSearchSettings:
    """The sample budget (the paper: 20 per scenario) and the database's shape."""

    samples: int = 20
    islands: int = 4
    shots: int = 2
    island_capacity: int = 10
    reset_period: int = 10
    reset_fraction: float = 0.5

    def __post_init__(self) -> None:
        if self.samples < 1 or self.islands < 1 or self.shots < 1 or self.island_capacity < 1:
            raise ModevolveError("FunSearch: samples, islands, shots and capacity must be >= 1")
        if self.reset_period < 0 or not 0 <= self.reset_fraction < 1:
            raise ModevolveError("FunSearch: reset_period >= 0 and 0 <= reset_fraction < 1")


#: A program in the database, its score (total wait, s) and the sample that found it.
Entry = Scored


class ProgramsDatabase:
    """Islands of scored programs (best first), best-shot selection and island resets."""

    def __init__(
        self, settings: FunSearchSettings, rng: np.random.Generator, n_passengers: int = 1
    ) -> None:
        self.settings = settings
        self.rng = rng
        self.n_passengers = n_passengers
        self.islands: list[list[Entry]] = [[] for _ in range(settings.islands)]
        self.resets = 0

    def register(self, entry: Entry, island: int) -> bool:
        """Add `entry` to `island` unless it holds the same code; keep the best programs."""
        programs = self.islands[island]
        if any(e.key == entry.key for e in programs):
            return False
        programs.append(entry)
        programs.sort(key=lambda e: (e.fitness, e.sample))
        del programs[self.settings.island_capacity :]
        return entry in programs

    def sample_island(self) -> int:
        return int(self.rng.integers(len(self.islands)))

    def prompt_programs(self, island: int) -> list[Entry]:
        """The island's best `shots` programs, sorted worst to best (the prompt's v0, v1, ...)."""
        best = self.islands[island][: self.settings.shots]
        return list(reversed(best))

    def best(self) -> Entry:
        entries = [e for isl in self.islands for e in isl]
        return min(entries, key=lambda e: (e.fitness, e.sample))

    def island_best(self, island: int) -> float:
        programs = self.islands[island]
        return programs[0].fitness if programs else float("inf")

    def reset(self) -> list[int]:
        """Empty the worse islands and refound each with the best program of a random survivor;
        return the reset islands."""
        n = len(self.islands)
        n_reset = int(n * self.settings.reset_fraction)
        if n_reset == 0:
            return []
        jitter = self.rng.normal(0.0, 1e-6, size=n)  # breaks ties on the mean wait (min) scale
        best = [minutes(self.island_best(i), self.n_passengers) for i in range(n)]
        scores = np.array(best) + jitter
        order = np.argsort(-scores, kind="stable")  # worst (highest wait) first
        reset = sorted(int(i) for i in order[:n_reset])
        keep = [int(i) for i in order[n_reset:]]
        for i in reset:
            founder = self.islands[keep[int(self.rng.integers(len(keep)))]][0]
            self.islands[i] = [founder]
        self.resets += 1
        return reset


def best_shot_prompt(
    scenario: Scenario, shown: list[Entry], step_s: int = 300
) -> tuple[list[dict[str, str]], str]:
    """The messages showing `shown` as priority_v0.. (worst to best), and the name asked for."""
    parts = [problem_text(scenario, step_s), data_text(), "```python"]
    for i, e in enumerate(shown):
        code = rename(e.program.code, f"priority_v{i}")
        if i > 0:
            code = _with_doc(code, f"Improved version of `priority_v{i - 1}`.")
        parts.append(code.rstrip("\n"))
        parts.append("")
    k = len(shown)
    target = f"priority_v{k}"
    prev = f"priority_v{k - 1}"
    parts.append(f"def {target}(self, v, p):")
    parts.append(f'    """Improved version of `{prev}`."""')
    parts.append("```")
    parts.append(
        f"Write `{target}`, an improved version of `{prev}` (lower mean waiting time). Answer "
        f"with the complete function `def {target}(self, v, p):` in one ```python block."
    )
    user = "\n\n".join(parts[:2]) + "\n\n" + "\n".join(parts[2:])
    return [{"role": "system", "content": SYSTEM}, {"role": "user", "content": user}], target


def _with_doc(code: str, doc: str) -> str:
    """Insert a one-line docstring after the def line if the function has none."""
    lines = code.split("\n")
    if len(lines) > 1 and lines[1].strip().startswith(('"""', "'''")):
        return code
    indent = "    "
    if len(lines) > 1 and lines[1].strip():
        indent = lines[1][: len(lines[1]) - len(lines[1].lstrip())] or indent
    return "\n".join([lines[0], f'{indent}"""{doc}"""', *lines[1:]])


def funsearch(
    scenario: Scenario,
    proposer: SearchProposer,
    *,
    seed: int = 0,
    settings: FunSearchSettings | None = None,
    evaluator: Evaluator | None = None,
    **sim: Unpack[SimOptions],
) -> SearchResult:
    """Run the search on `scenario`; the result's `best` is the lowest-total-wait program.
    `evaluator` scores the programs instead (`sets.SetEvaluator`: on a training set, with a
    budget that may stop the search before `settings.samples`)."""
    settings = FunSearchSettings() if settings is None else settings
    run = SearchRun("funsearch", proposer, seed, evaluator or Evaluator(scenario, **sim))
    evaluate = run.evaluate
    db = ProgramsDatabase(settings, run.rng, evaluate.n_passengers)
    seed_program = parse_priority_code(SEED_CODE, SEED_THOUGHT)
    seed_eval, _ = evaluate(seed_program)
    founder = Entry(seed_program, seed_eval.fitness, -1)
    for i in range(settings.islands):
        db.register(founder, i)
    for s in range(settings.samples):
        if run.stopped():
            break
        if settings.reset_period and s > 0 and s % settings.reset_period == 0:
            db.reset()
        island = db.sample_island()
        shown = db.prompt_programs(island)
        messages, target = best_shot_prompt(scenario, shown, evaluate.step_s)
        req = SearchRequest(
            messages,
            "funsearch",
            "best-shot",
            tuple(e.shown() for e in shown),
            sample=s,
            rng_seed=seed,
            target=target,
        )
        answer, ev = run.query(req, generation=s, island=island)
        if answer.program is not None and ev is not None and ev.valid:
            db.register(Entry(answer.program, ev.fitness, s), island)
        run.history.append(db.best().fitness)
    best = db.best()
    program = best.program
    if program.function_name != "priority":
        program = parse_priority_code(canonical(program.code), program.thought)
    return run.result(program, best.fitness, asdict(settings), {"resets": db.resets})


class FunSearch:
    """FunSearch as a `SearchMethod`: `samples` programs (default population x iterations when
    both are given, else the paper's 20)."""

    name = "funsearch"
    salt = 0xF5
    strategies: Mapping[str, int] = MappingProxyType({"best-shot": 0})
    answer: Literal["function", "thought"] = "function"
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
        """With a budgeted `evaluator`, samples go on until its budget is spent (at most its
        query cap)."""
        if evaluator is not None and evaluator.query_cap is not None:
            samples = evaluator.query_cap
        if samples is None:
            samples = population * iterations if population and iterations else 20
        settings = FunSearchSettings(samples=samples)
        return funsearch(
            scenario, proposer, seed=seed, settings=settings, evaluator=evaluator, **sim
        )


SEARCHES.register(FunSearch())
