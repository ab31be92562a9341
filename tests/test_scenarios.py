from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from modevolve.errors import DataError
from modevolve.scenarios import (
    SUITE,
    default_horizon,
    load_instance,
    make_scenario,
    resolve_scenario,
    save_instance,
    suite_scenario,
)


def test_generator_is_deterministic(nyc) -> None:
    a = make_scenario(nyc, 50, 20, 900, seed=7)
    b = make_scenario(nyc, 50, 20, 900, seed=7)
    c = make_scenario(nyc, 50, 20, 900, seed=8)
    assert a.requests == b.requests and a.vehicles == b.vehicles
    assert a.requests != c.requests


def test_generator_follows_od_frequency(chicago) -> None:
    sc = make_scenario(chicago, 20000, 5, 600, seed=1)
    idx = chicago.index
    counts = np.zeros((19, 19))
    for q in sc.requests:
        counts[idx[q.origin], idx[q.destination]] += 1
        assert 0 <= q.time < 600
    share = counts / counts.sum()
    assert np.abs(share - chicago.od_frequency).sum() < 0.05  # total variation, 2*TV
    assert np.trace(counts) == 0  # intrazonal pairs have probability 0


@pytest.mark.parametrize("key", list(SUITE))
def test_suite_sizes(key: str) -> None:
    sc = suite_scenario("nyc", key)
    p, c, t = SUITE[key]
    assert (len(sc.requests), len(sc.vehicles), sc.horizon) == (p, c, t)


def test_s2_is_the_released_instance() -> None:
    sc = suite_scenario("chicago", "S2")
    assert "instance_P65_C80_T600" in sc.source
    assert sc.seed is None


def test_instance_round_trip(tmp_path: Path, nyc) -> None:
    sc = make_scenario(nyc, 30, 10, 900, seed=3)
    save_instance(sc, tmp_path / "inst")
    back = load_instance(tmp_path / "inst")
    assert back.horizon == 900
    assert sorted(back.requests, key=lambda q: q.id) == sorted(sc.requests, key=lambda q: q.id)
    assert back.vehicles == sc.vehicles


def test_default_horizon() -> None:
    assert default_horizon(0) == 300
    assert default_horizon(299) == 300
    assert default_horizon(300) == 600
    assert default_horizon(1199) == 1200


def test_horizon_from_directory_without_json(tmp_path: Path, nyc) -> None:
    sc = make_scenario(nyc, 10, 3, 900, seed=1)
    save_instance(sc, tmp_path / "i")
    (tmp_path / "i" / "scenario.json").unlink()
    last = max(q.time for q in sc.requests)
    assert load_instance(tmp_path / "i", "nyc").horizon == default_horizon(last)
    assert load_instance(tmp_path / "i", "nyc", horizon=5000).horizon == 5000


def _write(tmp_path: Path, passengers: str, taxis: str = "taxi_id,start_pos,arrival_time\n0,4,0\n"):
    d = tmp_path / "bad"
    d.mkdir()
    (d / "passengers.csv").write_text(passengers)
    (d / "taxis.csv").write_text(taxis)
    return d


def test_malformed_csv(tmp_path: Path) -> None:
    d = _write(tmp_path, "passenger_id,origin,destination,arrival_time\n0,4,x,10\n")
    with pytest.raises(DataError, match=r"passengers.csv, row 2, column destination: 'x'"):
        load_instance(d, "nyc")


def test_missing_column(tmp_path: Path) -> None:
    d = _write(tmp_path, "passenger_id,origin,arrival_time\n0,4,10\n")
    with pytest.raises(DataError, match="missing column"):
        load_instance(d, "nyc")


def test_unknown_zone(tmp_path: Path) -> None:
    d = _write(tmp_path, "passenger_id,origin,destination,arrival_time\n0,4,999,10\n")
    with pytest.raises(DataError, match=r"row 2, column destination: unknown zone 999"):
        load_instance(d, "nyc")


def test_negative_time(tmp_path: Path) -> None:
    d = _write(tmp_path, "passenger_id,origin,destination,arrival_time\n0,4,261,-3\n")
    with pytest.raises(DataError, match="negative time -3"):
        load_instance(d, "nyc")


def test_wrong_time_slot(tmp_path: Path) -> None:
    d = _write(tmp_path, "passenger_id,origin,destination,arrival_time,time_slot\n0,4,261,310,0\n")
    with pytest.raises(DataError, match="time_slot"):
        load_instance(d, "nyc")


def test_request_outside_horizon(tmp_path: Path) -> None:
    d = _write(tmp_path, "passenger_id,origin,destination,arrival_time\n0,4,261,700\n")
    with pytest.raises(DataError, match="not inside the horizon"):
        load_instance(d, "nyc", horizon=600)


def test_resolve_scenario_forms(tmp_path: Path) -> None:
    assert resolve_scenario("nyc", "s3").label.startswith("S3")
    assert resolve_scenario("nyc", "P10_C5_T300", seed=2).seed == 2
    with pytest.raises(DataError, match="neither"):
        resolve_scenario("nyc", "nonsense")
