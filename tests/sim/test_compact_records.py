"""Compact runs (issue 23, bounded memory): per-passenger records as arrays, no event log; the
summary, the records CSV and the invariant check are those of a usual run."""

from __future__ import annotations

import gc
import json
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from modevolve.registry import run_method
from modevolve.scenarios import resolve_scenario
from modevolve.sim import (
    COMPACT_MIN_REQUESTS,
    TIMING_KEYS,
    SimResult,
    check_invariants,
    compact_mode,
    compact_records,
)

SCRIPT = Path(sys.executable).with_name("modevolve")
needs_script = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MODEVOLVE_LLM")}
    return {**env, "COLUMNS": "100"}


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(SCRIPT), *args], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=120
    )


def both(
    city: str, spec: str, semantics: str, reposition: str = "none"
) -> tuple[SimResult, SimResult]:
    sc = resolve_scenario(city, spec)
    out = []
    for on in (False, True):
        with compact_records(on):
            out.append(run_method(sc, "two-level", semantics=semantics, reposition=reposition))
    return out[0], out[1]


def results(m: dict[str, object]) -> dict[str, object]:
    return {k: v for k, v in m.items() if k not in TIMING_KEYS}


CASES = [
    ("nyc", "S2", "paper", "none"),
    ("nyc", "P300_C40_T1800", "online", "lp"),  # repositioning moves on the taxis' timelines
    ("chicago", "DAY_P3000_C60_H07-09", "online", "none"),
]


@pytest.mark.parametrize(("city", "spec", "semantics", "reposition"), CASES)
def test_compact_run_has_the_same_summary_csv_and_check(
    tmp_path: Path, city: str, spec: str, semantics: str, reposition: str
) -> None:
    usual, compact = both(city, spec, semantics, reposition)
    assert usual.arrays is None and usual.events and usual.records
    assert compact.arrays is not None and not compact.events and not compact.records
    assert results(compact.metrics) == results(usual.metrics)  # bit-identical floats
    assert np.array_equal(compact.waits(), usual.waits())
    usual.write_records_csv(tmp_path / "a.csv")
    compact.write_records_csv(tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert check_invariants(usual) == check_invariants(compact) == []
    if reposition != "none":
        assert compact.moves and compact.metrics["reposition_moves"] > 0


def test_the_csv_is_written_in_chunks_in_request_order(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Many chunks, in the scenario's request order (a day's ids are not its time order), an
    unserved passenger as a usual run writes one."""
    monkeypatch.setattr("modevolve.sim.records.CSV_CHUNK", 7)
    usual, compact = both("chicago", "DAY_P3000_C60_H07-09", "online")
    assert compact.arrays is not None and len(compact.scenario.requests) > 10 * 7
    usual.write_records_csv(tmp_path / "a.csv")
    compact.write_records_csv(tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    times = [q.time for q in compact.scenario.requests]
    assert times != sorted(times)
    a = compact.arrays
    cols = ("n_finished", "vehicle", "pickup_arrival", "pickup", "dropoff")
    unserved = replace(a, **{c: getattr(a, c).copy() for c in cols})
    unserved.n_finished[1] = 0
    for c in cols[1:]:
        getattr(unserved, c)[1] = -1
    replace(compact, arrays=unserved).write_records_csv(tmp_path / "c.csv")
    rows = (tmp_path / "c.csv").read_text().splitlines()
    q = compact.scenario.requests[1]
    assigned = a.assigned[1]
    assert rows[2] == f"{q.id},{q.origin},{q.destination},{q.time},{assigned},-1,-1,-1,-1,-1,False"
    assert rows[1].endswith(",True") and len(rows) == len(times) + 1


def test_the_compact_check_finds_broken_records() -> None:
    _, compact = both("nyc", "P300_C40_T1800", "online", "lp")
    a = compact.arrays
    assert a is not None
    broken = replace(
        a,
        n_assigned=a.n_assigned.copy(),
        n_finished=a.n_finished.copy(),
        pickup=a.pickup.copy(),
        pickup_arrival=a.pickup_arrival.copy(),
        last_assigned=a.last_assigned.copy(),
    )
    broken.n_assigned[0] = 0
    broken.n_finished[1] = 2
    broken.pickup[2] = compact.scenario.requests[2].time - 1
    broken.pickup_arrival[3] -= 10_000  # before its taxi could get there
    broken.last_assigned[4] = -7
    problems = check_invariants(replace(compact, arrays=broken))
    ids = [q.id for q in compact.scenario.requests]
    for needle in (
        f"passenger {ids[0]}: never assigned",
        f"passenger {ids[1]}: 2 'picked_up' events",
        f"passenger {ids[2]}: picked up at",
        f"reached passenger {ids[3]} at",
        f"passenger {ids[4]}: served by",
    ):
        assert any(needle in p for p in problems), (needle, problems)
    move = compact.moves[0]
    bad = replace(compact, moves=(replace(move, arrive=move.arrive + 1), *compact.moves[1:]))
    assert any("takes" in p for p in check_invariants(bad))


def test_compact_mode_is_scoped() -> None:
    assert not compact_mode()
    with compact_records():
        assert compact_mode()
        with compact_records(False):
            assert not compact_mode()
    assert not compact_mode()


@needs_script
def test_simulate_records_is_the_usual_csv_and_summary(tmp_path: Path) -> None:
    """`simulate --records` runs compact: the same bytes and summary numbers as a usual run."""
    args = ["--scenario", "P300_C40_T1800", "--semantics", "online", "--reposition", "lp"]
    proc = run_cli("simulate", *args, "--records", "r.csv", "--json", "s.json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    usual, _ = both("nyc", "P300_C40_T1800", "online", "lp")
    usual.write_records_csv(tmp_path / "usual.csv")
    assert (tmp_path / "r.csv").read_bytes() == (tmp_path / "usual.csv").read_bytes()
    summary = json.loads((tmp_path / "s.json").read_text())
    for key, value in results(usual.metrics).items():
        assert summary[key] == value, key
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "s.json", "usual.csv"]


@needs_script
def test_ctrl_c_leaves_no_records_file(tmp_path: Path) -> None:
    """An interrupted run leaves neither the records file nor a temporary one."""
    args = ["simulate", "--scenario", "DAY_P40000_C400", "--semantics", "online"]
    proc = subprocess.Popen(
        [str(SCRIPT), *args, "--records", "r.csv"],
        cwd=tmp_path,
        env=_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        time.sleep(6)
        assert proc.poll() is None, proc.communicate()
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode != 0
    assert list(tmp_path.iterdir()) == []


def test_large_runs_are_compact_without_records() -> None:
    from modevolve.cli.simulate import compact_run

    assert compact_run(10, True) and not compact_run(COMPACT_MIN_REQUESTS - 1, False)
    assert compact_run(COMPACT_MIN_REQUESTS, False)


def test_a_compact_run_keeps_a_fraction_of_the_memory() -> None:
    """What a finished run holds on to (traced Python allocations with the result alive): the
    usual run's records and event log against the compact arrays (over 500 bytes a passenger
    less; both hold the same per-step summaries)."""
    sc = resolve_scenario("nyc", "DAY_P3000_C60_H07-10")
    run_method(sc, "greedy", semantics="online")  # imports and caches out of the measure
    kept = []
    for on in (False, True):
        gc.collect()
        tracemalloc.start()
        with compact_records(on):
            res = run_method(sc, "greedy", semantics="online")
        gc.collect()
        kept.append(tracemalloc.get_traced_memory()[0])
        tracemalloc.stop()
        del res
    usual, compact = kept
    assert compact * 2 < usual and usual - compact > 500 * len(sc.requests), kept
