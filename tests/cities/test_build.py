"""`modevolve data build` / `compare`: synthetic trip files with hand-computed matrices."""

from __future__ import annotations

import csv
import json
import sys
from datetime import datetime, timedelta
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from modevolve.cities import load_city
from modevolve.cities.build import (
    DROP_REASONS,
    build_city,
    fill_travel_times,
    pair_medians,
    parse_peak,
    resolve_zones,
)
from modevolve.cities.compare import compare_cities, comparison_tables
from modevolve.cities.profile import read_profile
from modevolve.cli.data import data_app
from modevolve.errors import DataError
from modevolve.scenarios import resolve_scenario

pl = pytest.importorskip("polars")

ZONES = [1, 2, 3]
TUE = datetime(2024, 1, 2)  # a Tuesday
SAT = datetime(2024, 1, 6)


def _trip(
    day: datetime, hh: int, mm: int, o: int | None, d: int, s: float | None, miles: float | None = 1
) -> tuple[datetime, float | None, int | None, int, float | None]:
    return (day + timedelta(hours=hh, minutes=mm), s, o, d, miles)


KEPT = [
    *[_trip(TUE, 12, 0, 1, 2, s) for s in (600, 620, 640, 700)],
    _trip(TUE, 21, 59, 1, 2, 1000, miles=0),  # zero distance: no speed check
    *[_trip(TUE, 15, 0, 2, 1, s, miles=None) for s in (500, 510, 520, 530, 540, 550)],
    *[_trip(TUE, 13, 0, 2, 3, 300) for _ in range(5)],
    *[_trip(TUE, 14, 0, 3, 2, 400) for _ in range(5)],
    *[_trip(TUE, 16, 0, 1, 3, 2000) for _ in range(2)],  # sparse: 2 < min_trips
]
DROPPED = {
    "missing": [_trip(TUE, 13, 0, None, 2, 600), _trip(TUE, 13, 0, 1, 2, None)],
    "outside_zones": [_trip(TUE, 13, 0, 99, 2, 600), *[_trip(TUE, 13, 0, 1, 99, 600)] * 2],
    "off_peak": [
        _trip(TUE, 11, 59, 1, 2, 600),
        _trip(TUE, 22, 0, 1, 2, 600),
        _trip(TUE, 3, 0, 1, 2, 10),  # also too short: the first reason wins
    ],
    "weekend": [_trip(SAT, 13, 0, 1, 2, 5000)],
    "intrazonal": [_trip(TUE, 13, 0, 1, 1, 300)],
    "non_positive_duration": [_trip(TUE, 13, 0, 1, 2, 0), _trip(TUE, 13, 0, 1, 2, -60)],
    "too_short": [_trip(TUE, 13, 0, 1, 2, 30)],
    "too_long": [_trip(TUE, 13, 0, 1, 2, 4 * 3600)],
    "too_fast": [_trip(TUE, 13, 0, 2, 3, 600, miles=30)],  # 290 km/h
}
ROWS = KEPT + [t for ts in DROPPED.values() for t in ts]
COUNTS = np.array([[0, 5, 2], [6, 0, 5], [0, 5, 0]], dtype=float)
# observed medians 1->2 640, 2->1 525, 2->3 300, 3->2 400; filled 1->3 = 640+300, 3->1 = 400+525
TRAVEL = np.array([[0, 640, 940], [525, 0, 300], [925, 400, 0]], dtype=float)


def write_tlc(folder: Path, rows: list = ROWS, parts: int = 2) -> list[Path]:
    """TLC-like yellow-taxi parquet files (extra columns included), split into `parts` months."""
    files = []
    for k in range(parts):
        chunk = rows[k::parts]
        pickup = [r[0] for r in chunk]
        df = pl.DataFrame(
            {
                "VendorID": [2] * len(chunk),
                "tpep_pickup_datetime": pickup,
                "tpep_dropoff_datetime": [
                    None if r[1] is None else r[0] + timedelta(seconds=r[1]) for r in chunk
                ],
                "PULocationID": [r[2] for r in chunk],
                "DOLocationID": [r[3] for r in chunk],
                "trip_distance": [r[4] for r in chunk],
                "fare_amount": [12.5] * len(chunk),
            },
            schema_overrides={"PULocationID": pl.Int32, "DOLocationID": pl.Int32},
        )
        files.append(folder / f"yellow_tripdata_2024-0{k + 1}.parquet")
        df.write_parquet(files[-1])
    return files


def write_chicago(path: Path, rows: list = ROWS) -> Path:
    """Chicago taxi-trips CSV: 12-hour time stamps, thousands separators, empty = missing."""

    def stamp(t: datetime) -> str:
        return t.strftime("%m/%d/%Y %I:%M:%S %p")

    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "Trip ID",
                "Trip Start Timestamp",
                "Trip End Timestamp",
                "Trip Seconds",
                "Trip Miles",
                "Pickup Community Area",
                "Dropoff Community Area",
                "Fare",
            ]
        )
        for i, (t, s, o, d, miles) in enumerate(rows):
            seconds = "" if s is None else f"{s:,.0f}"  # "14,400"
            end = stamp(t.replace(minute=0))  # rounded, as Chicago's: unused
            dist, origin = ("" if x is None else x for x in (miles, o))
            w.writerow([f"id{i}", stamp(t), end, seconds, dist, origin, d, "$12.25"])
    return path


def write_generic(path: Path, rows: list = ROWS) -> Path:
    """Generic CSV: ISO time stamps, dropoff time instead of seconds, distance in km."""
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["start", "end", "from", "to", "dist_km"])
        for t, s, o, d, miles in rows:
            end = "" if s is None else (t + timedelta(seconds=s)).isoformat()
            km = "" if miles is None else miles * 1.609344
            w.writerow([t.isoformat(), end, "" if o is None else o, d, km])
    return path


def read_matrix(path: Path) -> np.ndarray:
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["", *map(str, ZONES)]
    assert [int(r[0]) for r in rows[1:]] == ZONES
    return np.array([[float(x) for x in r[1:]] for r in rows[1:]])


def check_city(out: Path, weekdays: bool = True) -> None:
    counts, travel = COUNTS.copy(), TRAVEL.copy()
    if not weekdays:  # the Saturday 5000 s trip is kept: 1->2 median (640 + 700) / 2
        counts[0, 1] += 1
        travel[0, 1], travel[0, 2] = 670, 970
    assert np.array_equal(read_matrix(out / "travel_time_peak.csv"), travel)
    assert np.array_equal(read_matrix(out / "trip_counts.csv"), counts)
    assert np.array_equal(read_matrix(out / "od_frequency.csv"), counts / counts.sum())
    city = load_city(out)
    assert city.zone_ids == tuple(ZONES)
    assert np.array_equal(city.travel_time, travel)
    np.testing.assert_allclose(city.od_frequency, counts / counts.sum(), rtol=1e-15)


def expected_dropped(weekdays: bool = True) -> dict[str, int]:
    out = {k: len(v) for k, v in DROPPED.items()}
    if not weekdays:
        out["weekend"] = 0
    return out


@pytest.fixture()
def tlc_files(tmp_path: Path) -> list[Path]:
    return write_tlc(tmp_path)


def test_tlc_parquet_known_answer(tmp_path: Path, tlc_files: list[Path]) -> None:
    out = tmp_path / "city"
    rep = build_city("nyc-tlc", [str(tmp_path / "yellow_*.parquet")], "1,2,3", out, weekdays=True)
    assert rep.dropped == expected_dropped()
    assert list(rep.dropped) == list(DROP_REASONS)
    assert rep.rows_read == len(ROWS) and rep.rows_kept == len(KEPT)
    assert (rep.pairs_observed, rep.pairs_filled, rep.pairs_with_trips) == (4, 2, 5)
    assert rep.filled_pairs == [(1, 3), (3, 1)]
    assert [Path(f.path) for f in rep.inputs] == tlc_files
    check_city(out)
    meta = json.loads((out / "build.json").read_text())
    assert meta["counts"] == {
        "read": len(ROWS),
        "kept": len(KEPT),
        "dropped": len(ROWS) - len(KEPT),
        "dropped_by_reason": expected_dropped(),
    }
    assert meta["pairs"]["filled_pairs"] == ["1->3", "3->1"]
    assert meta["filters"]["peak"] == "12-22" and meta["filters"]["weekdays_only"] is True
    assert [i["file"] for i in meta["inputs"]] == [f.name for f in tlc_files]
    assert all(
        i["bytes"] == f.stat().st_size for i, f in zip(meta["inputs"], tlc_files, strict=True)
    )
    assert meta["period"]["first_pickup"].startswith("2024-01-02 12:00")
    assert "Floyd-Warshall" in meta["rules"]["travel_time_peak"]


def test_weekend_trips_kept_without_weekday_filter(tmp_path: Path, tlc_files: list[Path]) -> None:
    out = tmp_path / "city"
    rep = build_city("nyc-tlc", tlc_files, [1, 2, 3], out)
    assert rep.dropped == expected_dropped(weekdays=False)
    check_city(out, weekdays=False)


def test_chicago_csv_known_answer(tmp_path: Path) -> None:
    trips = write_chicago(tmp_path / "Taxi_Trips_2023.csv")
    out = tmp_path / "chi"
    rep = build_city("chicago", [trips], [1, 2, 3], out, peak="12-22", weekdays=True)
    assert rep.dropped == expected_dropped()
    check_city(out)


def test_generic_csv_with_column_mapping(tmp_path: Path) -> None:
    trips = write_generic(tmp_path / "trips.csv")
    columns = {"pickup": "start", "dropoff": "end", "origin": "from", "destination": "to"}
    columns["km"] = "dist_km"
    out = tmp_path / "gen"
    rep = build_city("generic", [trips], "1-3", out, peak="12-22", weekdays=True, columns=columns)
    assert rep.dropped == expected_dropped()
    check_city(out)


def test_peak_window_wraps_midnight(tmp_path: Path) -> None:
    rows = [_trip(TUE, h, 30, 1, 2, 600) for h in range(24)] + [_trip(TUE, 5, 0, 2, 1, 600)]
    write_tlc(tmp_path, rows, parts=1)
    rep = build_city("nyc-tlc", [tmp_path], "1,2", tmp_path / "c", peak="22-6", min_trips=1)
    assert rep.rows_kept == 8 + 1 and rep.dropped["off_peak"] == 16
    assert parse_peak("0-24") == (0, 24)
    for bad in ("12", "5-5", "0-25", "a-b"):
        with pytest.raises(DataError, match="peak"):
            parse_peak(bad)


def test_demand_profile_counts_every_hour(tmp_path: Path) -> None:
    """`demand_profile.csv`: pickups per hour over the whole day (the peak and duration filters
    do not apply), records missing a zone or outside the zones not counted; a DAY scenario of
    the built city draws its hours from it."""
    rows = [_trip(TUE, h, 30, 1, 2, 600) for h in range(24)] + [_trip(TUE, 5, 0, 1, 2, 10)]
    rows += [_trip(TUE, 6, 10, 2, 1, 600), _trip(TUE, 7, 0, 1, 99, 600)]
    rows.append(_trip(TUE, 7, 0, None, 2, 600))
    write_tlc(tmp_path, rows, parts=1)
    rep = build_city("nyc-tlc", [tmp_path], "1,2", tmp_path / "c", peak="0-24", min_trips=1)
    expected = [2 if h in (5, 6) else 1 for h in range(24)]
    assert rep.trips_by_hour == expected
    meta = json.loads((tmp_path / "c" / "build.json").read_text())
    assert meta["demand_profile"]["trips_by_hour"] == expected
    shares = read_profile(tmp_path / "c" / "demand_profile.csv")
    assert shares == pytest.approx([n / 26 for n in expected])
    sc = resolve_scenario(str(tmp_path / "c"), "DAY_P50_C2", seed=3)
    assert sc.horizon == 86400 and len(sc.requests) == 50


def test_zone_names_from_zones_file(tmp_path: Path, tlc_files: list[Path]) -> None:
    lookup = tmp_path / "taxi_zone_lookup.csv"
    lookup.write_text(
        'LocationID,Borough,Zone,service_zone\n1,EWR,"Newark Airport",EWR\n'
        "2,Queens,Jamaica Bay,Boro Zone\n3,Bronx,Allerton,Boro Zone\n"
    )
    build_city("nyc-tlc", tlc_files, lookup, tmp_path / "c", weekdays=True)
    assert load_city(tmp_path / "c").zone_names == ("Newark Airport", "Jamaica Bay", "Allerton")
    assert resolve_zones("nyc")[0] == list(load_city("nyc").zone_ids)


def test_shortest_path_rule() -> None:
    nan = np.nan
    median = np.array(
        [[nan, 100, nan, 50], [nan, nan, 100, nan], [10, nan, nan, nan], [nan, 500, 20, nan]]
    )
    counts = np.where(np.isnan(median), 0, 5)
    counts[3, 1] = 4  # sparse: 3->1 is filled although it has a median of 500 s
    travel, filled = fill_travel_times(median, counts, 5, [1, 2, 3, 4])
    assert travel[0, 2] == 50 + 20  # 0->3->2 beats 0->1->2 (200)
    assert travel[2, 1] == 10 + 100 and travel[1, 0] == 100 + 10
    assert travel[3, 1] == 20 + 10 + 100  # 3->2->0->1
    assert travel[1, 3] == 100 + 10 + 50
    assert (travel.diagonal() == 0).all() and not filled.diagonal().any()
    observed = [(0, 1), (0, 3), (1, 2), (2, 0), (3, 2)]
    assert sorted(zip(*np.nonzero(~filled & (counts >= 5)), strict=True)) == observed
    assert filled.sum() == 12 - len(observed) and filled[3, 1]


def test_unreachable_pair_is_an_error() -> None:
    median = np.array([[np.nan, 100.0], [np.nan, np.nan]])
    with pytest.raises(DataError, match=r"no travel time for 1 zone pairs \(2->1\)"):
        fill_travel_times(median, np.array([[0, 5], [0, 0]]), 5, [1, 2])


def test_pair_medians_from_histogram() -> None:
    o = np.array([1, 1, 1, 2, 7])
    d = np.array([2, 2, 2, 1, 1])
    s = np.array([300.0, 100.0, 200.0, 50.0, 9.0])
    n = np.array([1, 2, 1, 3, 9])  # 1->2: 100, 100, 200, 300 -> 150; zone 7 ignored
    counts, median = pair_medians(o, d, s, n, [1, 2])
    assert counts.tolist() == [[0, 4], [3, 0]]
    assert median[0, 1] == 150 and median[1, 0] == 50 and np.isnan(median[0, 0])


def test_observed_pairs_keep_their_median() -> None:
    median = np.array([[np.nan, 900.0, 100.0], [np.nan, np.nan, np.nan], [np.nan, 100.0, np.nan]])
    median[1, 0] = median[1, 2] = median[2, 0] = 100.0
    travel, filled = fill_travel_times(median, np.full((3, 3), 9), 5, [1, 2, 3])
    assert travel[0, 1] == 900 and not filled.any()  # not replaced by 1->3->2 = 200


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"source": "uber"}, "unknown source 'uber'"),
        ({"source": "generic"}, "map the column of pickup, origin, destination"),
        ({"columns": {"pickup": "nope"}}, "missing column 'nope' \\(pickup\\)"),
        ({"columns": {"speed": "x"}}, "unknown column role 'speed'"),
        ({"zones": "1"}, "at least 2 zones"),
        ({"zones": "manhattan-ish"}, "not a file, a shipped city"),
        ({"trips": ["nothere_*.parquet"]}, "matches no file"),
        ({"min_trips": 0}, "min_trips"),
        (
            {"zones": "7,8"},
            r"no trips left after filtering: read 38 rows \(missing 2, outside_zones 36\)",
        ),
    ],
)
def test_bad_inputs_raise_data_error(
    tmp_path: Path, tlc_files: list[Path], kwargs: dict, message: str
) -> None:
    args = {"source": "nyc-tlc", "trips": tlc_files, "zones": "1,2,3", "out": tmp_path / "c"}
    args.update(kwargs)
    with pytest.raises(DataError, match=message):
        build_city(**args)


def test_missing_tlc_column_and_unreadable_file(tmp_path: Path) -> None:
    pl.DataFrame({"tpep_pickup_datetime": [TUE], "PULocationID": [1]}).write_parquet(
        tmp_path / "a.parquet"
    )
    with pytest.raises(DataError, match=r"a\.parquet: missing column 'tpep_dropoff_datetime'"):
        build_city("nyc-tlc", [tmp_path / "a.parquet"], "1,2", tmp_path / "c")
    (tmp_path / "b.parquet").write_text("not parquet")
    with pytest.raises(DataError, match=r"b\.parquet: cannot read as parquet"):
        build_city("nyc-tlc", [tmp_path / "b.parquet"], "1,2", tmp_path / "c")
    (tmp_path / "c.json").write_text("{}")
    with pytest.raises(DataError, match="unknown format"):
        build_city("nyc-tlc", [tmp_path / "c.json"], "1,2", tmp_path / "c")


def test_existing_city_needs_force(tmp_path: Path, tlc_files: list[Path]) -> None:
    build_city("nyc-tlc", tlc_files, "1,2,3", tmp_path / "c")
    with pytest.raises(DataError, match="--force"):
        build_city("nyc-tlc", tlc_files, "1,2,3", tmp_path / "c")
    build_city("nyc-tlc", tlc_files, "1,2,3", tmp_path / "c", weekdays=True, overwrite=True)
    check_city(tmp_path / "c")


def test_missing_polars_gives_install_hint(
    tmp_path: Path, tlc_files: list[Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "polars", None)
    with pytest.raises(DataError, match=r"pip install 'modevolve\[data\]'"):
        build_city("nyc-tlc", tlc_files, "1,2,3", tmp_path / "c")


def test_compare_cities(tmp_path: Path, tlc_files: list[Path]) -> None:
    build_city("nyc-tlc", tlc_files, "1,2,3", tmp_path / "week", weekdays=True)
    build_city("nyc-tlc", tlc_files, "1,2,3", tmp_path / "all")
    same = compare_cities(tmp_path / "week", tmp_path / "week")
    assert same["travel_time"]["max_abs_s"] == 0 and same["od_frequency"]["tv_distance"] == 0
    res = compare_cities(tmp_path / "all", load_city(tmp_path / "week"), top=2)
    tt = res["travel_time"]
    assert res["zones"]["common"] == 3 and res["zones"]["only_a"] == []
    assert tt["max_abs_s"] == 30 and tt["max_abs_pair"] == "1->2"  # 670 vs 640 (and 970 vs 940)
    assert tt["mean_abs_s"] == pytest.approx(60 / 6)
    assert tt["max_rel"] == pytest.approx(30 / 640)
    p, q = (COUNTS + np.eye(3)[0:1].T @ np.eye(3)[1:2]) / 24, COUNTS / 23
    assert res["od_frequency"]["tv_distance"] == pytest.approx(0.5 * np.abs(p - q).sum())
    assert res["top_pairs"]["a"][0] == {"pair": "1->2", "share": 6 / 24, "share_other": 5 / 23}
    assert len(comparison_tables(res)) == 3
    with pytest.raises(DataError, match="share 0 zones"):
        compare_cities(tmp_path / "week", "nyc")


runner = CliRunner()


def test_cli_build_and_compare(tmp_path: Path, tlc_files: list[Path]) -> None:
    out = tmp_path / "city"
    args = ["build", "--source", "nyc-tlc", "--zones", "1,2,3", "--out", str(out), "--weekdays"]
    res = runner.invoke(data_app, [*args, "--trips", *map(str, tlc_files)])
    assert res.exit_code == 0, res.output
    assert "rows kept" in res.output and "too_fast" in res.output
    check_city(out)
    res = runner.invoke(data_app, ["compare", str(out), str(out)])
    assert res.exit_code == 0, res.output
    assert "OD total-variation distance" in res.output and "top OD pairs" in res.output
    res = runner.invoke(data_app, ["compare", str(out), str(out), "--json"])
    assert json.loads(res.output)["travel_time"]["mean_abs_s"] == 0


def test_cli_generic_columns_and_errors(tmp_path: Path) -> None:
    trips = write_generic(tmp_path / "trips.csv")
    out = tmp_path / "gen"
    cols = ["pickup=start", "dropoff=end", "origin=from", "destination=to", "km=dist_km"]
    args = ["build", "--source", "generic", "--zones", "1,2,3", "--out", str(out), str(trips)]
    args += ["--peak", "12-22", "--weekdays", *[x for c in cols for x in ("--column", c)]]
    res = runner.invoke(data_app, args)
    assert res.exit_code == 0, res.output
    check_city(out)
    res = runner.invoke(data_app, [*args, "--force", "--column", "pickup"])
    assert isinstance(res.exception, DataError) and "ROLE=NAME" in str(res.exception)
    res = runner.invoke(data_app, ["build", "--source", "x", "--zones", "1,2", "--out", "o", "f"])
    assert isinstance(res.exception, DataError) and "unknown source" in str(res.exception)


def test_chicago_dropoff_mapping_replaces_trip_seconds(tmp_path: Path) -> None:
    trips = write_chicago(tmp_path / "trips.csv")  # end stamps rounded down to the hour
    with pytest.raises(DataError, match="non_positive_duration 30"):
        build_city(
            "chicago", [trips], [1, 2, 3], tmp_path / "c", columns={"dropoff": "Trip End Timestamp"}
        )
