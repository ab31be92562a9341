"""Clairvoyant reference and the lower bound: exact execution, ordering against the methods."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from modevolve.baselines.clairvoyant import (
    ClairvoyantPlanner,
    ClairvoyantSettings,
    clairvoyant_plan,
    simulate_clairvoyant,
    wait_lower_bound,
    wait_lower_bound_s,
)
from modevolve.baselines.full_rl import FullRLPlanner, FullRLSettings, ValueTable
from modevolve.baselines.insertion import InsertionPlanner
from modevolve.cities import City
from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import ModevolveError
from modevolve.scenarios import Request, Scenario, Vehicle, make_scenario
from modevolve.sim import check_invariants, simulate

from .helpers import small_scenarios, three_zone_city

CITY = three_zone_city()
FAST = ClairvoyantSettings(max_passes=3)


def test_simulated_equals_planned_and_beats_greedy(nyc) -> None:
    for seed in range(3):
        sc = make_scenario(nyc, 25, 6, 900, seed=seed)
        plan = clairvoyant_plan(sc, FAST)
        res = simulate_clairvoyant(sc, FAST)
        assert check_invariants(res) == []
        assert res.total_wait_s == plan.planned_wait_s
        assert res.metrics["n_decisions"] == 1
        greedy = simulate(sc, GreedyDispatcher())
        assert res.total_wait_s <= greedy.total_wait_s


def test_restricted_planner_is_valid_under_paper_batching(nyc) -> None:
    sc = make_scenario(nyc, 25, 6, 900, seed=7)
    res = simulate(sc, ClairvoyantPlanner(sc, FAST))
    assert check_invariants(res) == []


def test_seed_runs_bound_the_reference(chicago) -> None:
    sc = make_scenario(chicago, 30, 6, 900, seed=11)
    other = simulate(sc, TwoLevelDispatcher())
    ref = simulate_clairvoyant(sc, ClairvoyantSettings(max_passes=0, seed_methods=()), [other])
    assert ref.total_wait_s <= other.total_wait_s


def test_lower_bound_uses_shortest_paths() -> None:
    """TR[1 -> 3] = 1000 but 1 -> 2 -> 3 takes 100 + 160: a taxi can be at 3 by 260."""
    tt = np.array([[0, 100, 1000], [100, 0, 160], [200, 150, 0]], dtype=float)
    city = City("tri", (1, 2, 3), ("A", "B", "C"), tt, np.ones((3, 3)), source="test")
    sc = Scenario(city, (Request(0, 3, 1, 0),), (Vehicle(0, 1, 0),), 600)
    assert wait_lower_bound_s(sc) == 260
    sc2 = Scenario(city, (Request(0, 2, 1, 0),), (Vehicle(0, 1, 30),), 600)
    assert wait_lower_bound_s(sc2) == 130  # available at 30, 100 s away
    assert wait_lower_bound(sc2) == pytest.approx(130 / 60)


def test_lower_bound_counts_second_jobs() -> None:
    """One taxi already at zone 1, two requests at zone 1 at t=0: one must wait for the other's
    ride 1 -> 2 (100 s) and the way back (100 s)."""
    reqs = (Request(0, 1, 2, 0), Request(1, 1, 2, 0))
    sc = Scenario(CITY, reqs, (Vehicle(0, 1, 0),), 600)
    assert wait_lower_bound_s(sc) == 200
    assert simulate_clairvoyant(sc).total_wait_s == 200


@functools.cache
def rl_seq_planner() -> list:
    """[an RL-Seq planner with a few training steps on CITY], or [] without torch."""
    try:
        from modevolve.baselines.rl_seq import RLSeqPlanner, RLSeqSettings, train_rl_seq

        settings = RLSeqSettings(hidden=16, iterations=5, batch=16, max_passengers=4, samples=2)
        return [RLSeqPlanner(train_rl_seq(CITY, settings, np.random.default_rng(0)))]
    except ModevolveError:
        return []


def methods(scenario: Scenario):
    zero = FullRLPlanner(ValueTable.zeros(scenario.city, FullRLSettings()))
    planners = [GreedyDispatcher(), TwoLevelDispatcher(), InsertionPlanner(), zero]
    for planner in planners + rl_seq_planner():
        yield simulate(scenario, planner)
        yield simulate(scenario, planner, semantics="online", interval=60)
    yield simulate_clairvoyant(scenario, FAST)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_scenarios(CITY))
def test_lower_bound_below_every_method(scenario: Scenario) -> None:
    bound = wait_lower_bound_s(scenario)
    results = list(methods(scenario))
    assert all(check_invariants(r) == [] for r in results)
    assert all(bound <= r.total_wait_s for r in results)
    ref = results[-1].total_wait_s
    assert ref <= results[0].total_wait_s  # clairvoyant <= greedy (its seed)
