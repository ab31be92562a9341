"""A day's taxis spread by the demand of its first simulated hour (`DAY_P.._C.._S`, issue 23);
without `_S` they start as before (uniform zones)."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chisquare

from modevolve.cities import load_city
from modevolve.cities.profile import demand_profile
from modevolve.reposition.forecast import forecast_for
from modevolve.scenarios import (
    Vehicle,
    day_taxi_start,
    make_day_scenario,
    origin_shares,
    resolve_scenario,
)

SCRIPT = Path(sys.executable).with_name("modevolve")
needs_script = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def zone_counts(sc_vehicles: tuple[Vehicle, ...], city_index: dict[int, int], n: int) -> np.ndarray:
    return np.bincount([city_index[v.start] for v in sc_vehicles], minlength=n)


def pooled_chisquare(counts: np.ndarray, shares: np.ndarray) -> float:
    """The p-value of `counts` against `shares`, the zones expecting under 5 taxis pooled."""
    expected = shares * counts.sum()
    big = expected >= 5
    obs, exp = counts[big], expected[big]
    if (~big).any():
        obs, exp = np.append(obs, counts[~big].sum()), np.append(exp, expected[~big].sum())
    return float(chisquare(obs, exp).pvalue)


def test_uniform_is_todays_draw() -> None:
    """Without `_S` the fourth draw of the day's generator is a uniform zone per taxi."""
    city = load_city("nyc")
    sc = resolve_scenario(city, "DAY_P500_C300", seed=4)
    assert day_taxi_start(sc.label) == "uniform"
    rng = np.random.default_rng(4)
    n = city.n_zones
    probs = city.od_frequency.ravel()
    rng.choice(n * n, size=500, p=probs / probs.sum())
    shares = np.array(demand_profile(city))
    rng.choice(len(shares), size=500, p=shares / shares.sum())
    rng.integers(0, 3600, size=500)
    starts = rng.integers(0, n, size=300)
    assert [v.start for v in sc.vehicles] == [city.zone_ids[int(s)] for s in starts]
    assert sc.vehicles == make_day_scenario(city, 500, 300, seed=4, taxi_start="uniform").vehicles


@pytest.mark.parametrize("city", ["nyc", "chicago"])
def test_spread_taxis_follow_the_origin_shares(city: str) -> None:
    """20,000 taxis of `_S` fit the first hour's expected origins (chi-square, fixed seed);
    the uniform start does not, so the test can tell them apart."""
    c = load_city(city)
    spread = resolve_scenario(c, "DAY_P10_C20000_S", seed=1)
    uniform = resolve_scenario(c, "DAY_P10_C20000", seed=1)
    forecast = forecast_for(spread)
    hour = forecast.expected(0, 3600)
    shares = hour / hour.sum()
    assert np.allclose(shares, np.array(origin_shares(c)))
    assert pooled_chisquare(zone_counts(spread.vehicles, c.index, c.n_zones), shares) > 0.01
    assert pooled_chisquare(zone_counts(uniform.vehicles, c.index, c.n_zones), shares) < 1e-6
    assert all(v.available == 0 for v in spread.vehicles)


def test_spread_keeps_the_requests_and_a_window_keeps_the_days_taxis() -> None:
    day = resolve_scenario("chicago", "DAY_P3000_C40", seed=5)
    spread = resolve_scenario("chicago", "DAY_P3000_C40_S", seed=5)
    assert spread.label == "DAY_P3000_C40_S" and day_taxi_start(spread.label) == "demand"
    assert spread.requests == day.requests and spread.vehicles != day.vehicles
    win = resolve_scenario("chicago", "DAY_P3000_C40_H07-09_S", seed=5)
    assert win.label == "DAY_P3000_C40_H07-09_S" and win.vehicles == spread.vehicles
    assert win.requests == resolve_scenario("chicago", "DAY_P3000_C40_H07-09", seed=5).requests
    assert forecast_for(win).offset_s == 7 * 3600
    again = resolve_scenario("chicago", "DAY_P3000_C40_S", seed=5)
    assert again.vehicles == spread.vehicles  # deterministic from the seed
    other = resolve_scenario("chicago", "DAY_P3000_C40_S", seed=6)
    assert other.vehicles != spread.vehicles


def test_a_bad_taxi_start_is_refused() -> None:
    from modevolve.errors import DataError

    with pytest.raises(DataError, match="uniform or demand"):
        make_day_scenario("nyc", 10, 5, taxi_start="somewhere")


@needs_script
def test_scenario_make_and_simulate_a_spread_day(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MODEVOLVE_LLM")}

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [str(SCRIPT), *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120
        )

    made = run("scenario", "make", "--scenario", "DAY_P200_C3000_S", "--seed", "2", "inst")
    assert made.returncode == 0, made.stderr
    with (tmp_path / "inst" / "taxis.csv").open() as fh:
        zones = [int(row["start_pos"]) for row in csv.DictReader(fh)]
    c = load_city("nyc")
    counts = np.bincount([c.index[z] for z in zones], minlength=c.n_zones)
    shares = np.array(origin_shares(c))
    assert pooled_chisquare(counts, shares) > 0.01
    expected = resolve_scenario(c, "DAY_P200_C3000_S", seed=2)
    assert zones == [v.start for v in expected.vehicles]
    sim = run(
        "simulate", "--scenario", "DAY_P200_C50_S", "--semantics", "online", "--method",
        "greedy", "--json", "s.json",
    )  # fmt: skip
    assert sim.returncode == 0, sim.stderr
    assert '"scenario": "DAY_P200_C50_S"' in (tmp_path / "s.json").read_text()
    bad = run("simulate", "--scenario", "DAY_P200_C50_X")
    assert bad.returncode == 2 and "_S" in bad.stderr
