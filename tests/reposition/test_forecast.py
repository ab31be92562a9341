"""The forecast reads no request: instances that differ only in their future requests forecast
alike, and so move their taxis alike until the first request that differs."""

from __future__ import annotations

import numpy as np
import pytest

from modevolve.registry import make_planner
from modevolve.reposition import DemandForecast, forecast_for
from modevolve.scenarios import Request, Scenario, make_day_scenario, make_scenario
from modevolve.sim import simulate

CUT = 300


def with_other_future(sc: Scenario, seed: int) -> Scenario:
    """`sc` with every request at or after CUT redrawn (origin, destination, time)."""
    rng = np.random.default_rng(seed)
    z = sc.city.zone_ids
    reqs = tuple(
        q
        if q.time < CUT
        else Request(
            q.id,
            z[int(rng.integers(len(z)))],
            z[int(rng.integers(len(z)))],
            int(rng.integers(CUT, sc.horizon)),
        )
        for q in sc.requests
    )
    return Scenario(sc.city, reqs, sc.vehicles, sc.horizon, sc.label, sc.seed, sc.source)


def test_forecast_ignores_future_requests(nyc) -> None:
    a = make_scenario(nyc, 65, 80, 600, seed=3)
    b = with_other_future(a, 7)
    assert [q for q in a.requests if q.time >= CUT] != [q for q in b.requests if q.time >= CUT]
    fa, fb = forecast_for(a), forecast_for(b)
    assert fa == fb
    for t in range(0, 900, 30):
        assert np.array_equal(fa.expected(t, t + 300), fb.expected(t, t + 300))


@pytest.mark.parametrize("policy", ["lp", "lookahead"])
def test_moves_agree_until_the_future_differs(nyc, policy) -> None:
    a = make_scenario(nyc, 65, 80, 600, seed=3)
    b = with_other_future(a, 7)
    runs = [
        simulate(
            sc,
            make_planner("two-level", scenario=sc, objective="first-job-wait", reposition=policy),
            semantics="online",
        )
        for sc in (a, b)
    ]
    before = [[m for m in r.moves if m.depart < CUT] for r in runs]
    assert before[0] and before[0] == before[1]


def test_rate_and_origin_shares(nyc) -> None:
    sc = make_scenario(nyc, 65, 80, 600, seed=0)
    f = forecast_for(sc)
    rows = nyc.od_frequency.sum(axis=1)
    assert np.allclose(f.expected(0, 600), 65 * rows / rows.sum())
    assert f.expected(0, 300).sum() == pytest.approx(32.5)
    assert f.expected(450, 900).sum() == pytest.approx(65 * 150 / 600)
    assert f.expected(600, 900).sum() == 0


def test_a_day_follows_its_profile(nyc) -> None:
    from modevolve.cities.profile import demand_profile

    day = make_day_scenario(nyc, 2000, 50, seed=1, horizon=7200)
    f = forecast_for(day)
    shares = demand_profile(nyc)
    assert f.requests == 2000 and f.hourly == shares
    assert f.share_of(0, 3600) == pytest.approx(shares[0])
    assert f.share_of(1800, 5400) == pytest.approx(shares[0] / 2 + shares[1] / 2)
    assert f.share_of(7200, 9000) == 0  # past the window the instance keeps
    whole = DemandForecast(f.origin_share, 2000, 86400, shares)
    assert whole.share_of(0, 86400) == pytest.approx(1.0)


def test_a_day_window_forecasts_its_real_hours(nyc) -> None:
    """`DAY_P.._C.._H08-10` starts at simulated time 0 but forecasts hours 8 and 9, not 0 and 1."""
    from modevolve.cities.profile import demand_profile
    from modevolve.scenarios import resolve_scenario

    shares = demand_profile(nyc)
    f = forecast_for(resolve_scenario(nyc, "DAY_P2000_C50_H08-10", seed=1))
    assert f.offset_s == 8 * 3600 and f.horizon == 7200 and f.requests == 2000
    assert f.share_of(0, 3600) == pytest.approx(shares[8])
    assert f.share_of(1800, 5400) == pytest.approx(shares[8] / 2 + shares[9] / 2)
    assert f.share_of(7200, 9000) == 0  # past the window
    assert f.expected(0, 3600).sum() == pytest.approx(2000 * shares[8])
    assert shares[8] != pytest.approx(shares[0])
    assert forecast_for(resolve_scenario(nyc, "DAY_P2000_C50", seed=1)).offset_s == 0
