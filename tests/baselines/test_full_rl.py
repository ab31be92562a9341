"""Full RL (Xu et al. 2018): TD(0) by hand on a two-zone toy, advantages, training, planning."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modevolve.baselines.full_rl import (
    TRAIN_SEED_MIN,
    FullRLPlanner,
    FullRLSettings,
    Transition,
    ValueTable,
    advantages,
    load_or_train,
    td_update,
    train_full_rl,
    transitions_of,
)
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.scenarios import SUITE_SEED_BASE, Request, Scenario, Vehicle, make_scenario
from modevolve.sim import check_invariants, simulate

from .helpers import two_zone_city

TOY = FullRLSettings(bin_s=100, n_bins=3, gamma=0.5, alpha=0.5, episodes=0)
TINY = FullRLSettings(episodes=4, shapes=((12, 5, 600),))
GRID = 2**-21  # half the value grid


def test_td_updates_by_hand() -> None:
    """V(s) += 0.5 (R + 0.5^(dt/100) V(s') - V(s)), bins of 100 s, three bins, in order."""
    table = ValueTable.zeros(two_zone_city(), TOY)
    v = table.values
    td_update(table, [Transition(0, 0, 1, 100, -1.0)], TOY.alpha)
    assert v[0, 0] == pytest.approx(-0.5)  # 0.5 * (-1 + 0.5 * 0 - 0)
    td_update(table, [Transition(1, 100, 0, 250, -2.0)], TOY.alpha)
    assert v[1, 1] == pytest.approx(-1.0)  # V(0, bin 2) = 0
    td_update(table, [Transition(0, 0, 1, 100, -1.0)], TOY.alpha)
    assert v[0, 0] == pytest.approx(-1.0)  # -0.5 + 0.5 * (-1 + 0.5 * -1 + 0.5)
    td_update(table, [Transition(1, 0, 0, 50, 0.0)], TOY.alpha)  # s' = (0, bin 0)
    # half a bin: gamma^0.5, on the value grid (a multiple of 2^-20)
    assert v[1, 0] == pytest.approx(0.5 * math.sqrt(0.5) * -1.0, abs=GRID)
    assert v[1, 0] * 2**20 == round(v[1, 0] * 2**20)
    td_update(table, [Transition(0, 200, 0, None, -3.0), Transition(1, 250, 1, 400, -1.0)], 0.5)
    assert v[0, 2] == pytest.approx(-1.5)  # terminal next state: target = R
    assert v[1, 2] == pytest.approx(-0.5)  # s' at t=400 is past the last bin: V(s') = 0
    td_update(table, [Transition(0, 300, 1, 400, -5.0)], 0.5)  # s itself terminal: no update
    np.testing.assert_allclose(
        v, [[-1.0, 0.0, -1.5], [0.5 * math.sqrt(0.5) * -1.0, -1.0, -0.5]], atol=GRID
    )


def test_advantage_formula() -> None:
    city = two_zone_city()
    table = ValueTable.zeros(city, TOY)
    table.values[:] = [[-1.0, -2.0, -3.0], [-4.0, -5.0, -6.0]]
    p = AssignmentProblem(
        taxi_ids=np.array([0]),
        start=np.array([0]),
        available=np.array([0]),
        passenger_ids=np.array([7]),
        origin=np.array([1]),
        destination=np.array([0]),
        request=np.array([40]),
        tt=city.tt,
        zone_ids=city.zone_ids,
    )
    adv, drop = advantages(table, p.start, p.available, p, np.arange(1))
    # arrive 100, wait 60 s = 1 unit, drop 200 (bin 2, zone 0): 0.5^2 * -3 - (-1) - 1
    assert drop[0, 0] == 200
    assert adv[0, 0] == (0.25 * -3.0 + 1.0 - 1.0) * 2**20  # in units of the value grid


def test_transitions_follow_the_driven_trajectory() -> None:
    """One taxi at zone 1 serves 0 (1->2, t=0) then 1 (2->2, t=500): serve, idle, serve, end."""
    city = two_zone_city()
    sc = Scenario(city, (Request(0, 1, 2, 0), Request(1, 2, 2, 500)), (Vehicle(0, 1, 0),), 600)
    res = simulate(sc, FullRLPlanner(ValueTable.zeros(city, TOY)))
    trs = transitions_of(res, 60.0)
    # pickup 10 (wait 10 s), drop 110; idle at zone 2 until the decision at 300 (the request
    # of t=500 is handed over then), arrive 310, pickup 500 (no wait), drop 510
    assert trs == [
        Transition(1, 510, 1, None, 0.0),
        Transition(1, 300, 1, 510, -0.0),
        Transition(1, 110, 1, 300, 0.0),
        Transition(0, 0, 1, 110, -10 / 60),
    ]


def test_training_is_deterministic_and_roundtrips(tmp_path, nyc) -> None:
    a = train_full_rl(nyc, TINY, np.random.default_rng(3), seed=3)
    b = train_full_rl(nyc, TINY, np.random.default_rng(3), seed=3)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.values.shape == (nyc.n_zones, TINY.n_bins) and (a.values <= 0).all()
    assert a.values.any()
    a.save(tmp_path / "v")
    loaded = FullRLPlanner.load(tmp_path / "v.npz").table
    np.testing.assert_array_equal(loaded.values, a.values)
    assert loaded.settings == TINY and loaded.seed == 3 and loaded.city == "nyc"
    meta = (tmp_path / "v.json").read_text()
    assert all(k in meta for k in ('"bins"', '"gamma"', '"episodes"', '"seed"', '"city"'))


def test_cache_trains_once(tmp_path, nyc) -> None:
    first = load_or_train(nyc, TINY, 1, tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    again = load_or_train(nyc, TINY, 1, tmp_path)
    np.testing.assert_array_equal(first.values, again.values)


def test_training_seeds_are_disjoint_from_the_suite() -> None:
    assert TRAIN_SEED_MIN > SUITE_SEED_BASE + 9


def test_end_to_end_planner(nyc) -> None:
    sc = make_scenario(nyc, 30, 8, 900, seed=5)
    planner = FullRLPlanner(settings=TINY, seed=0, cache_dir=None)  # trains on first use
    res = simulate(sc, planner)
    assert check_invariants(res) == []
    assert planner.table is not None and planner.table.city == "nyc"
    again = simulate(sc, FullRLPlanner(planner.table))
    assert again.total_wait_s == res.total_wait_s
