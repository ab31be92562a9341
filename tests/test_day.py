"""City days (issue 23): `DAY_P.._C..` scenarios drawn from each city's time-of-day profile, the
decision times and peak memory of `simulate --json`, and progress in simulated hours."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rich.console import Console

from modevolve.cities import BUILTIN_CITIES, load_city
from modevolve.cities.profile import HOURS, demand_profile, profile_file, read_profile
from modevolve.cli.progress import SimProgress
from modevolve.dispatch import GreedyDispatcher
from modevolve.errors import DataError
from modevolve.scenarios import DAY_S, make_day_scenario, resolve_scenario
from modevolve.sim import TIMING_KEYS, simulate, watching

SCRIPT = Path(sys.executable).with_name("modevolve")
needs_script = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")
DECISION_KEYS = ("decision_p50_s", "decision_p99_s", "decision_max_s", "peak_rss_mb")


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MODEVOLVE_LLM")}
    return subprocess.run(
        [str(SCRIPT), *args],
        cwd=cwd,
        env={**env, "COLUMNS": "100"},
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


@pytest.mark.parametrize("city", sorted(BUILTIN_CITIES))
def test_shipped_profiles_are_24_shares_summing_to_one(city: str) -> None:
    shares = demand_profile(load_city(city))
    assert len(shares) == HOURS and min(shares) > 0
    assert sum(shares) == pytest.approx(1.0, abs=1e-12)
    assert shares.index(min(shares)) in (3, 4, 5)  # the night trough


@pytest.mark.parametrize("city", sorted(BUILTIN_CITIES))
def test_request_hours_follow_the_profile(city: str) -> None:
    """On a large sample every hour's share of requests is the profile's within 0.4 points
    (more than 5 standard errors); a day is fully determined by its seed."""
    sc = make_day_scenario(city, 100_000, 1, seed=1)
    times = np.array([r.time for r in sc.requests])
    assert sc.horizon == DAY_S and len(times) == 100_000 and times.max() < DAY_S
    hist = np.bincount(times // 3600, minlength=HOURS) / len(times)
    assert np.abs(hist - np.array(demand_profile(sc.city))).max() < 0.004
    again = make_day_scenario(city, 100_000, 1, seed=1)
    assert again.requests == sc.requests and again.vehicles == sc.vehicles


def test_seeds_draw_other_days_and_a_window_keeps_the_day_start() -> None:
    a, b = (resolve_scenario("nyc", "DAY_P2000_C50", seed=s) for s in (1, 2))
    assert a.label == b.label == "DAY_P2000_C50"
    assert [r.time for r in a.requests] != [r.time for r in b.requests]
    assert [v.start for v in a.vehicles] != [v.start for v in b.vehicles]
    window = resolve_scenario("nyc", "DAY_P2000_C50", seed=1, horizon=6 * 3600)
    assert window.horizon == 6 * 3600
    assert window.requests == tuple(r for r in a.requests if r.time < 6 * 3600)


def test_od_pairs_are_drawn_as_the_generator_draws_them() -> None:
    """The day's OD pairs are the first draw of the same generator as P.._C.._T.. names."""
    day = resolve_scenario("chicago", "DAY_P300_C20", seed=7)
    flat = resolve_scenario("chicago", "P300_C20_T600", seed=7)
    assert [(r.origin, r.destination) for r in day.requests] == [
        (r.origin, r.destination) for r in flat.requests
    ]


@pytest.mark.parametrize(
    ("spec", "horizon", "needle"),
    [
        ("DAY_P2000", None, "DAY_P<requests>_C<taxis>"),
        ("day_p10_c5", None, "DAY_P<requests>_C<taxis>"),
        ("DAY_P10_C0", None, "taxis must be 1 to 50,000"),
        ("DAY_P500001_C5", None, "passengers must be 1 to 500,000"),
        ("DAY_P10_C5", 90_000, "lasts 86400 s"),
    ],
)
def test_bad_day_names_say_what_a_day_is(spec: str, horizon: int | None, needle: str) -> None:
    with pytest.raises(DataError) as e:
        resolve_scenario("nyc", spec, horizon=horizon)
    assert needle in str(e.value) and "\n" not in str(e.value)


def test_profile_files_are_checked(tmp_path: Path) -> None:
    good = "hour,share\n" + "".join(f"{h},{1 / 24:.6f}\n" for h in range(24))
    (tmp_path / "p.csv").write_text(good)
    assert read_profile(tmp_path / "p.csv") == pytest.approx([1 / 24] * 24)
    bad = {
        "missing hour": "hour,share\n" + "".join(f"{h},{1 / 23}\n" for h in range(23)),
        "sum": "hour,share\n" + "".join(f"{h},0.05\n" for h in range(24)),
        "negative": good.replace("3,0.041667", "3,-0.041667"),
        "header": good.replace("hour,share", "h,s"),
        "twice": good.replace("3,0.041667", "2,0.041667"),
    }
    for name, text in bad.items():
        (tmp_path / f"{name}.csv").write_text(text)
        with pytest.raises(DataError, match=str(tmp_path)):
            read_profile(tmp_path / f"{name}.csv")


def test_a_city_folder_without_a_profile_says_so(tmp_path: Path) -> None:
    folder = tmp_path / "town"
    src = profile_file(load_city("nyc")).parent
    folder.mkdir()
    for name in ("zones.csv", "travel_time_peak.csv", "od_frequency.csv"):
        shutil.copy(src / name, folder / name)
    with pytest.raises(DataError, match=r"no demand_profile\.csv"):
        resolve_scenario(str(folder), "DAY_P10_C2")
    shutil.copy(src / "demand_profile.csv", folder)
    assert len(resolve_scenario(str(folder), "DAY_P10_C2").requests) == 10


def test_decision_times_are_timing_keys_and_leave_results_alone() -> None:
    sc = resolve_scenario("nyc", "DAY_P400_C10", seed=3)
    a, b = (simulate(sc, GreedyDispatcher(), "online") for _ in range(2))
    m = a.metrics
    assert 0 <= m["decision_p50_s"] <= m["decision_p99_s"] <= m["decision_max_s"]
    assert m["decision_max_s"] <= m["wall_s"]
    assert set(DECISION_KEYS[:3]) <= set(TIMING_KEYS) and "peak_rss_mb" in TIMING_KEYS
    assert a.records == b.records and a.steps[0].keys() == b.steps[0].keys()
    assert {k: v for k, v in m.items() if k not in TIMING_KEYS} == {
        k: v for k, v in b.metrics.items() if k not in TIMING_KEYS
    }


def test_plain_progress_is_one_line_per_simulated_hour() -> None:
    out = io.StringIO()
    progress = SimProgress(Console(file=out, force_terminal=False, width=200), delay_s=0.0)
    sc = resolve_scenario("chicago", "DAY_P600_C20", seed=1)
    with watching(progress):
        simulate(sc, GreedyDispatcher(), "online")
        time.sleep(0.2)
    progress.close()
    lines = out.getvalue().splitlines()
    assert lines and all(s.startswith("simulating: decision step ") for s in lines), lines
    assert all("decisions/s" in s and "of 24.0 h)" in s for s in lines)
    hours = [int(s.split("simulated time ")[1].split()[0]) // 3600 for s in lines]
    assert hours == sorted(set(hours)) and len(lines) <= 26  # at most one a simulated hour


@needs_script
def test_simulate_a_day_from_the_command_line(tmp_path: Path) -> None:
    proc = run(
        "simulate", "--scenario", "DAY_P2000_C50", "--semantics", "online", "--method",
        "greedy", "--json", "s.json", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["scenario"] == "DAY_P2000_C50" and s["horizon_s"] == DAY_S
    assert s["n_requests"] == s["n_served"] == 2000
    assert 0 <= s["decision_p50_s"] <= s["decision_p99_s"] <= s["decision_max_s"] < s["wall_s"]
    assert 10 < s["peak_rss_mb"] < 4096
    assert "decision p50 / p99 / max (ms)" in proc.stdout


@needs_script
@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--scenario", "DAY_P2000_C50_T600"], "DAY_P<requests>_C<taxis>"),
        (["--scenario", "DAY_P0_C50"], "passengers must be 1 to 500,000"),
    ],
)
def test_bad_day_names_are_one_line_errors(tmp_path: Path, args: list[str], needle: str) -> None:
    proc = run("simulate", *args, "--semantics", "online", cwd=tmp_path)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr


def test_a_window_is_those_hours_of_the_same_day_shifted_to_zero() -> None:
    day = make_day_scenario("nyc", 3000, 40, seed=5)
    win = resolve_scenario("nyc", "DAY_P3000_C40_H07-09", seed=5)
    want = [(r.id, r.origin, r.destination, r.time - 7 * 3600) for r in day.requests]
    got = [(r.id, r.origin, r.destination, r.time) for r in win.requests]
    assert got == [w for w in want if 0 <= w[3] < 7200] and got
    assert win.horizon == 7200 and win.label == "DAY_P3000_C40_H07-09"
    assert win.vehicles == day.vehicles
    first = resolve_scenario("nyc", "DAY_P3000_C40_H07-09", seed=5, horizon=600)
    assert [r.time for r in first.requests] == [t for *_, t in got if t < 600]


@needs_script
def test_simulate_a_day_window_from_the_command_line(tmp_path: Path) -> None:
    day = make_day_scenario("chicago", 2000, 50, seed=3)
    in_hour = sum(1 for r in day.requests if 8 * 3600 <= r.time < 9 * 3600)
    proc = run(
        "simulate", "--city", "chicago", "--scenario", "DAY_P2000_C50_H08-09", "--scenario-seed",
        "3", "--semantics", "online", "--reposition", "lp", "--json", "s.json", cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["scenario"] == "DAY_P2000_C50_H08-09" and s["horizon_s"] == 3600
    assert s["n_requests"] == in_hour > 0 and s["reposition_moves"] > 0


@needs_script
@pytest.mark.parametrize(
    ("spec", "needle"),
    [("DAY_P2000_C50_H09-08", "0 <= a < b <= 24"), ("DAY_P2000_C50_H20-25", "0 <= a < b <= 24")],
)
def test_a_bad_window_is_one_line(tmp_path: Path, spec: str, needle: str) -> None:
    proc = run("simulate", "--scenario", spec, cwd=tmp_path)
    assert proc.returncode == 2 and needle in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
