"""The harmony-search decisions (Alg. "Generate New Individual"): operators and parents per step.

For each decision step t: if U(0,1) > HMCR the step explores (W1, random inference); otherwise an
elite parent is selected (IndividualSelect), reduced to its objective and fitness (TokenSelect),
and lambda ~ Bernoulli(PAR) picks W2 (heuristic improvement) or W3 (innovative generation).
Every draw comes from a generator seeded by (seed, generation, slot), so a resumed run repeats
exactly the same decisions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from modevolve.evolve.individual import Individual


@dataclass(frozen=True, slots=True)
class StepPlan:
    """What one step of a new individual will do: the operator and (for W2/W3) the parent id."""

    operator: str
    parent: int | None = None


def rng_for(seed: int, *keys: int) -> np.random.Generator:
    """An independent generator for (seed, keys...): decisions don't depend on execution order."""
    return np.random.default_rng([seed, *keys])


def ranked(population: Sequence[Individual]) -> list[Individual]:
    """Best first: valid fitness ascending, failed runs last, ties by id."""
    return sorted(population, key=lambda ind: ind.sort_key())


def select_parent(
    population: Sequence[Individual], rng: np.random.Generator, how: str = "rank"
) -> Individual | None:
    """IndividualSelect: an elite parent; `rank` weights the k-th best by (N - k), `tournament`
    returns the better of two uniform draws. Individuals without fitness are never parents."""
    pool = [ind for ind in ranked(population) if ind.fitness is not None]
    if not pool:
        return None
    if how == "tournament":
        a, b = rng.integers(len(pool), size=2)
        return pool[min(int(a), int(b))]
    n = len(pool)
    weights = np.arange(n, 0, -1, dtype=float)
    return pool[int(rng.choice(n, p=weights / weights.sum()))]


def plan_individual(
    population: Sequence[Individual],
    n_steps: int,
    *,
    hmcr: float,
    par: float,
    rng: np.random.Generator,
    par_selects: str = "W2",
    selection: str = "rank",
) -> tuple[StepPlan, ...]:
    """Operators and parents for every step of one new individual (Alg. 1)."""
    other = "W3" if par_selects == "W2" else "W2"
    out = []
    for _ in range(n_steps):
        if rng.random() > hmcr:
            out.append(StepPlan("W1"))
            continue
        parent = select_parent(population, rng, selection)
        if parent is None:
            out.append(StepPlan("W1"))
            continue
        lam = rng.random() < par
        out.append(StepPlan(par_selects if lam else other, parent.id))
    return tuple(out)


def survivors(old: Sequence[Individual], new: Sequence[Individual], n: int) -> list[Individual]:
    """SortPopulation: merge and keep the best N (elitist: the best is never lost)."""
    return ranked([*old, *new])[:n]
