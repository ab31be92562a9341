"""The harmony-search decisions: operator frequencies follow HMCR and PAR; elitism."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modevolve.evolve import Individual, plan_individual, ranked, survivors
from modevolve.evolve.harmony import rng_for, select_parent


def ind(i: int, fitness: float | None) -> Individual:
    return Individual(i, 0, fitness, None if fitness is None else fitness / 60, ())


POP = [ind(0, 500.0), ind(1, 300.0), ind(2, None), ind(3, 800.0), ind(4, 300.0)]


@pytest.mark.parametrize(("hmcr", "par"), [(0.9, 0.5), (0.5, 0.2), (0.1, 0.8)])
def test_operator_frequencies(hmcr: float, par: float) -> None:
    rng = np.random.default_rng(0)
    ops = [
        s.operator
        for _ in range(4000)
        for s in plan_individual(POP, 5, hmcr=hmcr, par=par, rng=rng)
    ]
    n = len(ops)
    assert ops.count("W1") / n == pytest.approx(1 - hmcr, abs=0.015)
    assert ops.count("W2") / n == pytest.approx(hmcr * par, abs=0.015)
    assert ops.count("W3") / n == pytest.approx(hmcr * (1 - par), abs=0.015)


def test_par_side_is_a_setting() -> None:
    rng = np.random.default_rng(1)
    ops = [
        s.operator
        for _ in range(3000)
        for s in plan_individual(POP, 3, hmcr=1.0, par=0.8, rng=rng, par_selects="W3")
    ]
    assert ops.count("W3") / len(ops) == pytest.approx(0.8, abs=0.02)


def test_parents_are_elite_and_valid() -> None:
    rng = np.random.default_rng(2)
    picks = [select_parent(POP, rng).id for _ in range(3000)]
    assert 2 not in picks  # a failed run is never a parent
    counts = {i: picks.count(i) for i in (0, 1, 3, 4)}
    assert counts[1] > counts[0] > counts[3]  # rank-weighted: better is likelier
    assert select_parent([ind(7, None)], rng) is None


def test_failed_runs_rank_last() -> None:
    assert [p.id for p in ranked(POP)] == [1, 4, 0, 3, 2]


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.one_of(st.none(), st.floats(0, 1e6)), min_size=1, max_size=8),
    st.lists(st.one_of(st.none(), st.floats(0, 1e6)), min_size=0, max_size=8),
    st.integers(1, 8),
)
def test_elitism_never_loses_the_best(old, new, n) -> None:
    olds = [ind(i, f) for i, f in enumerate(old)]
    news = [ind(100 + i, f) for i, f in enumerate(new)]
    kept = survivors(olds, news, n)
    assert len(kept) == min(n, len(olds) + len(news))
    valid = [f for f in old + new if f is not None]
    if valid:
        assert kept[0].fitness == min(valid)


def test_decisions_depend_only_on_seed_and_slot() -> None:
    a = plan_individual(POP, 4, hmcr=0.9, par=0.5, rng=rng_for(3, 2, 1))
    b = plan_individual(POP, 4, hmcr=0.9, par=0.5, rng=rng_for(3, 2, 1))
    assert a == b
