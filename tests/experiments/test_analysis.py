"""Statistics, heat maps and the fleet state against hand-computed values and the simulator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from modevolve.experiments import analysis as an
from modevolve.experiments.runner import load_result

from ._tiny import TINY


def test_t_interval_matches_hand_computation() -> None:
    ci = an.t_interval([1.0, 2.0, 3.0, 4.0])
    half = 3.182446305284263 * math.sqrt(5 / 3) / 2  # t(0.975, 3) * sd / sqrt(n)
    assert ci.mean == 2.5 and ci.method == "t"
    assert ci.low == pytest.approx(2.5 - half) and ci.high == pytest.approx(2.5 + half)
    assert ci.significant
    one = an.t_interval([1.0])
    assert one.n == 1 and math.isnan(one.low) and not one.significant
    assert an.t_interval([]).n == 0


def test_bootstrap_is_seeded_and_brackets_the_mean() -> None:
    rng = np.random.default_rng(5)
    d = rng.normal(-1.0, 1.0, size=200)
    a, b = an.bootstrap_interval(d), an.bootstrap_interval(d)
    assert a == b and a.method == "bootstrap"
    assert a.low < a.mean < a.high and a.high < 0
    assert an.bootstrap_interval(np.zeros(10)).low == 0.0


def _rec(**cols) -> an.Records:
    return {k: np.asarray(v) for k, v in cols.items()}


def test_heatmap_and_slots_by_pickup_time() -> None:
    rec = _rec(
        id=[0, 1, 2, 3],
        origin=[1, 1, 2, 3],
        wait=[60, 180, 600, 0],
        pickup=[10, 590, 700, 1300],
        served=np.array([True, True, True, False]),
    )
    m = an.wait_heatmap(rec, (1, 2, 3), 600)
    assert m.shape == (3, 2)
    assert m[0, 0] == pytest.approx(2.0) and m[1, 1] == pytest.approx(10.0)
    assert np.isnan(m[2]).all()
    assert an.slots_to_finish(rec, 600) == 2
    capped = an.wait_heatmap(rec, (1, 2, 3), 300, max_slots=2)
    assert capped.shape == (3, 2) and capped[1, 1] == pytest.approx(10.0)


def test_paired_diffs_match_by_passenger() -> None:
    a = _rec(id=[0, 1, 2], wait=[60, 120, 0], served=np.array([True, True, False]))
    b = _rec(id=[2, 1, 0], wait=[60, 60, 120], served=np.array([True, True, True]))
    assert list(an.paired_wait_diffs(a, b)) == [-1.0, 1.0]


def test_fleet_state_reproduces_the_simulator_split(tiny_bench: Path) -> None:
    for spec in TINY.runs():
        if spec.method not in ("default", "greedy", "ours"):
            continue
        r = load_result(tiny_bench, spec.run_id)
        assert r is not None and r["status"] == "ok"
        rec = an.read_records(tiny_bench / r["files"]["records"])
        ev = an.read_events(tiny_bench / r["files"]["events"])
        occ, empty = an.fleet_seconds(rec, ev)
        assert occ == r["metrics"]["vehicle_occupied_s"]
        assert empty == r["metrics"]["vehicle_empty_s"]
        _, o, e, i = an.fleet_state(rec, ev, r["metrics"]["n_vehicles"], step_s=1)
        assert (o + e + i == r["metrics"]["n_vehicles"]).all() and (i >= 0).all()
        assert int(o.sum()) == occ and int(e.sum()) == empty
