"""The `heldout` suite (issue 22): its runs, its report's numbers on a hand-made bench directory,
the paired test, the raw CSV, a tiny real run and one cell run by the installed command."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from modevolve.evolve.executor import LocalExecutor
from modevolve.experiments.benchdir import BenchDir, load_bench
from modevolve.experiments.heldout_runs import policy_simulation
from modevolve.experiments.report_cells import SuiteCtx
from modevolve.experiments.report_heldout import RAW_COLUMNS, paired_p, render_heldout
from modevolve.experiments.runner import run_suite, scenario_of
from modevolve.experiments.suites import (
    HELDOUT_FULL,
    HELDOUT_QUICK,
    HeldoutConfig,
    RunFilter,
    RunSpec,
    Suite,
    get_suite,
    heldout_runs,
    row_label,
)
from modevolve.instance_sets import instance_scenario
from modevolve.registry import run_method

SCRIPT = Path(sys.executable).with_name("modevolve")
#: t_{0.975, 2} (two-sided 95% Student-t quantile with 2 degrees of freedom).
T_2 = 4.302652729911275


def _suite(cfg: HeldoutConfig) -> Suite:
    return Suite(
        "heldout", 1, "heldout", "Held-out", "tiny", "tiny", lambda q, p: heldout_runs(cfg, p)
    )


def test_full_and_quick_sizes() -> None:
    runs = get_suite("heldout").runs()
    cells = {(s.city, s.tag("cell"), s.semantics) for s in runs}
    assert len(cells) == 12  # 2 cities x S2/S6/S9 x 2 semantics
    ours = [s for s in runs if s.row == "ours-best"]
    assert len(ours) == 12 * 3 and {s.budget for s in ours} == {55}
    assert {s.sets[2] for s in ours if s.sets} == {tuple(range(10, 30))}
    fixed = [s for s in runs if s.method == "insertion"]
    assert {s.scenario_seed for s in fixed} == set(range(10, 30))
    rl = [s for s in runs if s.method == "full-rl"]
    assert len(rl) == 12 * 20 * 3  # every test instance, training seeds 0, 1, 2
    quick = get_suite("heldout").runs(quick=True)
    assert {(s.city, s.tag("cell"), s.semantics) for s in quick} == {
        ("nyc", "S2", "online"),
        ("chicago", "S2", "online"),
    }
    assert HELDOUT_QUICK.test == tuple(range(10, 20)) and HELDOUT_FULL.budget == 55
    with pytest.raises(Exception, match="test seeds"):
        HeldoutConfig(test=(4, 10))


def test_sets_are_part_of_the_identity_only_when_given() -> None:
    plain = RunSpec("default", "nyc", "S2")
    assert "sets" not in plain.identity() and "budget" not in plain.identity()
    s = heldout_runs(HeldoutConfig(cities=("nyc",), shapes=("S2",), runs=1))[0]
    assert s.sets is not None and RunSpec.from_dict(s.to_dict()) == s
    assert RunFilter.of(scenarios=["s2"])(
        RunSpec("default", "nyc", "P65_C80_T600", 3, tags=(("cell", "S2"),))
    )


def _write(root: Path, cfg: HeldoutConfig, waits: dict[tuple[str, int], Any]) -> list[RunSpec]:
    """A bench dir with hand-made results: `waits[(method, run)]` is (train mean, {seed: wait})
    for a search, `waits[(method, seed)]` the wait of a per-instance run."""
    specs = heldout_runs(cfg)
    bd = BenchDir(root)
    bd.write_manifest(
        "heldout",
        {
            "suite": "heldout",
            "version": 1,
            "kind": "heldout",
            "title": "t",
            "description": "d",
            "quick": False,
            "proposer": "offline",
            "runs": [s.to_dict() for s in specs],
        },
    )
    for s in specs:
        result: dict[str, Any] = {"run_id": s.run_id, "status": "ok", "method": s.method}
        empty = waits.get((s.row, "empty"))
        if s.sets is not None:
            train, test = waits[(s.method, s.run)]
            result["metrics"] = {"mean_wait_min": sum(test.values()) / len(test)}
            result["heldout"] = {
                "train_mean_wait_min": train,
                "test_mean_wait_min": sum(test.values()) / len(test),
                "test_per_instance": [
                    {"scenario_seed": k, "mean_wait_min": v} for k, v in test.items()
                ],
                "evaluations": 4,
                "llm_calls": 0,
                "budget": cfg.budget,
                "proposer": "offline",
            }
        else:
            result["metrics"] = {"mean_wait_min": waits[(s.row, s.scenario_seed)]}
            if empty is not None:
                result["metrics"]["empty_per_served_s"] = empty[s.scenario_seed]
        bd.write_result(result)
    return specs


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_report_numbers_match_hand_computed(tmp_path: Path) -> None:
    cfg = HeldoutConfig(
        cities=("nyc",),
        shapes=("S2",),
        semantics=("online",),
        train=(0,),
        validate=(),
        test=(10, 11, 12),
        budget=4,
        runs=2,
        methods=("ours-best", "insertion"),
    )
    waits: dict[tuple[str, int], Any] = {
        ("ours-best", 0): (0.5, {10: 1.0, 11: 2.0, 12: 3.0}),
        ("ours-best", 1): (1.5, {10: 3.0, 11: 2.0, 12: 5.0}),
        ("insertion", 10): 3.0,
        ("insertion", 11): 4.0,
        ("insertion", 12): 5.0,
    }
    specs = _write(tmp_path, cfg, waits)
    b = load_bench(tmp_path)
    lines = render_heldout(SuiteCtx(b, b.manifests[0], specs), bound=lambda c, s, k: 0.25)
    assert any("Ours (best)" in line for line in lines)
    rows = {r["method"]: r for r in _csv(b.dir.table_file("heldout", "heldout"))}
    ours = rows["ours-best"]  # per instance over the 2 runs: 2, 2, 4
    mean, sd = 8 / 3, math.sqrt(4 / 3)
    assert float(ours["mean_wait_min"]) == pytest.approx(mean)
    assert float(ours["ci95_low"]) == pytest.approx(mean - T_2 * sd / math.sqrt(3))
    assert float(ours["ci95_high"]) == pytest.approx(mean + T_2 * sd / math.sqrt(3))
    ins = rows["insertion"]
    assert float(ins["mean_wait_min"]) == pytest.approx(4.0)
    assert float(ins["ci95_low"]) == pytest.approx(4.0 - T_2 / math.sqrt(3))
    # differences -1, -2, -1: Wilcoxon exact two-sided p with n=3, all of one sign: 2/8
    assert float(ins["p_wilcoxon_vs_ours_best"]) == pytest.approx(0.25)
    assert ins["n_paired"] == "3" and ins["proposer"] == "offline"
    assert float(ins["diff_ours_best_minus_method_min"]) == pytest.approx(-4 / 3)
    assert float(rows["lower-bound"]["mean_wait_min"]) == pytest.approx(0.25)
    assert rows["lower-bound"]["p_wilcoxon_vs_ours_best"] == ""
    (gap,) = _csv(b.dir.table_file("heldout", "heldout_gap"))
    assert gap["method"] == "ours-best" and gap["runs"] == "2"
    assert float(gap["train_mean_wait_min"]) == pytest.approx(1.0)
    assert float(gap["test_mean_wait_min"]) == pytest.approx((2.0 + 10 / 3) / 2)
    assert float(gap["gap_train_minus_test_min"]) == pytest.approx(1.0 - (2.0 + 10 / 3) / 2)
    raw = _csv(b.dir.table_file("heldout", "heldout_raw"))
    assert tuple(raw[0]) == RAW_COLUMNS
    assert len(raw) == 2 * 3 + 3
    r1 = [r for r in raw if r["method"] == "ours-best" and r["run_seed"] == "1"]
    assert [(r["scenario_seed"], float(r["mean_wait_min"])) for r in r1] == [
        ("10", 3.0),
        ("11", 2.0),
        ("12", 5.0),
    ]
    assert {r["budget"] for r in r1} == {"4"} and {r["shape"] for r in raw} == {"S2"}


LP = "first-job-wait+reposition-lp"


def test_repositioning_rows_are_runs_of_their_own() -> None:
    runs = get_suite("heldout").runs(quick=True)
    lp = [s for s in runs if s.row == LP]
    assert len(lp) == 2 * 10 and {s.reposition for s in lp} == {"lp"}
    assert {s.method for s in lp} == {"first-job-wait"}
    rows = {s.row for s in runs}
    assert {"first-job-wait+reposition-lookahead", "insertion+reposition-lp"} <= rows
    plain = next(s for s in runs if s.method == "first-job-wait" and s.reposition is None)
    moved = next(s for s in lp if s.scenario_key == plain.scenario_key)
    assert "reposition" not in plain.identity() and moved.identity()["reposition"] == "lp"
    assert moved.run_id.startswith(LP + "_") and moved.run_id != plain.run_id
    assert RunSpec.from_dict(moved.to_dict()) == moved
    assert RunFilter.of(methods=[LP])(moved) and not RunFilter.of(methods=[LP])(plain)
    assert not RunFilter.of(methods=["first-job-wait"])(moved)
    assert row_label(LP) == "First-job wait (manual yardstick) + rebalancing LP"
    assert row_label("insertion+reposition-lp") == "Batch insertion + rebalancing LP"
    for bad in ("none", "teleport"):
        with pytest.raises(Exception, match="reposition"):
            RunSpec("first-job-wait", "nyc", "S2", reposition=bad)
    with pytest.raises(Exception, match="hybrid's policy"):
        HeldoutConfig(methods=("eoh+reposition-lp",))
    ours = [s for s in runs if s.row == "ours-best+reposition-lp"]
    searches = {s.run_id for s in runs if s.method == "ours-best" and s.sets is not None}
    assert len(ours) == 2 * 10 * 3 and {s.source.run_id for s in ours if s.source} == searches
    assert {(s.run, s.source.run) for s in ours if s.source} == {(0, 0), (1, 1), (2, 2)}


def test_report_has_the_repositioning_rows_and_empty_driving(tmp_path: Path) -> None:
    cfg = HeldoutConfig(
        cities=("nyc",),
        shapes=("S2",),
        semantics=("online",),
        train=(0,),
        validate=(),
        test=(10, 11, 12),
        budget=4,
        runs=1,
        methods=("ours-best", "first-job-wait", LP),
    )
    waits: dict[tuple[str, Any], Any] = {
        ("ours-best", 0): (0.5, {10: 1.0, 11: 2.0, 12: 3.0}),
        **{("first-job-wait", k): 3.0 for k in (10, 11, 12)},
        **{(LP, k): w for k, w in ((10, 1.5), (11, 2.4), (12, 3.2))},
        ("first-job-wait", "empty"): {10: 100.0, 11: 110.0, 12: 120.0},
        (LP, "empty"): {10: 300.0, 11: 330.0, 12: 390.0},
    }
    specs = _write(tmp_path, cfg, waits)
    b = load_bench(tmp_path)
    lines = render_heldout(SuiteCtx(b, b.manifests[0], specs), bound=None)
    assert any(
        line.startswith("| First-job wait (manual yardstick) + rebalancing LP | 3 | 2.37 |")
        for line in lines
    )
    rows = {r["method"]: r for r in _csv(b.dir.table_file("heldout", "heldout"))}
    assert float(rows[LP]["mean_wait_min"]) == pytest.approx(7.1 / 3)
    assert float(rows[LP]["diff_ours_best_minus_method_min"]) == pytest.approx(2.0 - 7.1 / 3)
    assert float(rows[LP]["empty_per_served_s"]) == pytest.approx(340.0)
    assert float(rows["first-job-wait"]["empty_per_served_s"]) == pytest.approx(110.0)
    assert rows["ours-best"]["empty_per_served_s"] == ""  # a search's test runs record none
    raw = _csv(b.dir.table_file("heldout", "heldout_raw"))
    assert [r["empty_per_served_s"] for r in raw if r["method"] == LP] == [
        "300.0",
        "330.0",
        "390.0",
    ]
    # LP 1.5, 2.4, 3.2 against first-job-wait 3, 3, 3: differences -1.5, -0.6, +0.2
    (moved,) = _csv(b.dir.table_file("heldout", "heldout_reposition"))
    assert (moved["method"], moved["base"], moved["n_paired"]) == (LP, "first-job-wait", "3")
    assert float(moved["change_pct"]) == pytest.approx(100 * (7.1 / 3 - 3.0) / 3.0)
    assert moved["lower_on"] == "2"
    assert float(moved["p_wilcoxon_vs_base"]) == pytest.approx(0.5)  # exact: W+ = 1 of 0..6
    assert float(moved["empty_ratio"]) == pytest.approx(340.0 / 110.0)
    assert any("-21.1%" in line and "3.09x" in line for line in lines)


def test_paired_p_on_known_cases() -> None:
    a = {k: 0.0 for k in range(6)}
    b = {k: float(k + 1) for k in range(6)}  # differences -1..-6: exact p = 2 / 2**6
    assert paired_p(a, b) == (6, pytest.approx(2 / 64))
    assert paired_p(a, a) == (6, 1.0)
    assert paired_p({1: 1.0}, {1: 2.0}) == (1, None)
    assert paired_p(a, {**b, 99: 5.0})[0] == 6  # only the instances both have


def test_tiny_real_run_scores_every_method_on_the_same_instances(tmp_path: Path) -> None:
    cfg = HeldoutConfig(
        cities=("nyc",),
        shapes=("S2",),
        semantics=("online",),
        train=(0,),
        validate=(1,),
        test=(10, 11),
        budget=2,
        runs=1,
        methods=("ours-best", "eoh", "default"),
    )
    suite = _suite(cfg)
    outcome = run_suite(suite, tmp_path, LocalExecutor("serial", 1), progress=False)
    assert set(outcome.status.values()) == {"ok"}, outcome.errors
    b = load_bench(tmp_path)
    render_heldout(SuiteCtx(b, b.manifests[0], list(suite.runs())), bound=None)
    raw = _csv(b.dir.table_file("heldout", "heldout_raw"))
    seeds = {m: {r["scenario_seed"] for r in raw if r["method"] == m} for m in cfg.methods}
    assert seeds == {m: {"10", "11"} for m in cfg.methods}
    sc = instance_scenario("nyc", "S2", 10)
    want = run_method(sc, "default", semantics="online").mean_wait_min
    got = [r for r in raw if r["method"] == "default" and r["scenario_seed"] == "10"]
    assert float(got[0]["mean_wait_min"]) == pytest.approx(float(want))
    ours = [r for r in raw if r["method"] == "ours-best"]
    assert {r["evaluations"] for r in ours} == {"2"}  # at most the budget


def test_ours_best_policy_with_the_lp_on_each_test_instance(tmp_path: Path) -> None:
    cfg = HeldoutConfig(
        cities=("nyc",),
        shapes=("S2",),
        semantics=("online",),
        train=(0,),
        validate=(),
        test=(10, 11),
        budget=2,
        runs=1,
        methods=("ours-best", "ours-best+reposition-lp"),
    )
    suite = _suite(cfg)
    only = RunFilter.of(methods=["ours-best+reposition-lp"])  # its source search runs too
    outcome = run_suite(suite, tmp_path, LocalExecutor("serial", 1), progress=False, only=only)
    assert list(outcome.status.values()).count("ok") == 3, outcome.errors
    b = load_bench(tmp_path)
    render_heldout(SuiteCtx(b, b.manifests[0], list(suite.runs())), bound=None)
    raw = _csv(b.dir.table_file("heldout", "heldout_raw"))
    plain = {
        r["scenario_seed"]: float(r["mean_wait_min"]) for r in raw if r["method"] == "ours-best"
    }
    moved = [r for r in raw if r["method"] == "ours-best+reposition-lp"]
    assert sorted(r["scenario_seed"] for r in moved) == ["10", "11"]
    assert all(float(r["mean_wait_min"]) < plain[r["scenario_seed"]] for r in moved)
    assert all(float(r["empty_per_served_s"]) > 0 for r in moved)
    (row,) = _csv(b.dir.table_file("heldout", "heldout_reposition"))
    assert (row["method"], row["base"], row["lower_on"]) == (
        "ours-best+reposition-lp",
        "ours-best",
        "2",
    )
    spec = next(s for s in suite.runs() if s.row == "ours-best+reposition-lp")
    without, _ = policy_simulation(
        replace(spec, reposition=None), scenario_of(spec), tmp_path, None
    )
    assert without.mean_wait_min == plain[str(spec.scenario_seed)]  # the search's own test wait


@pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")
def test_bench_heldout_runs_one_cell(tmp_path: Path) -> None:
    cmd = [str(SCRIPT), "bench", "heldout", "--quick", "--out", "b", "--executor", "serial"]
    cmd += ["--method", "greedy", "--scenario", "S2", "--city", "nyc"]
    cp = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    assert cp.returncode == 0, cp.stderr
    assert "10 runs executed" in cp.stdout
    runs = [json.loads(p.read_text()) for p in (tmp_path / "b" / "runs").glob("*.json")]
    assert sorted(r["spec"]["scenario_seed"] for r in runs) == list(range(10, 20))
    raw = _csv(tmp_path / "b" / "tables" / "heldout-quick_heldout_raw.csv")
    assert {r["method"] for r in raw} == {"greedy"} and len(raw) == 10


@pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")
def test_bench_heldout_runs_one_repositioning_cell(tmp_path: Path) -> None:
    cmd = [str(SCRIPT), "bench", "heldout", "--quick", "--out", "b", "--executor", "serial"]
    cmd += ["--method", LP, "--city", "nyc"]
    cp = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    assert cp.returncode == 0, cp.stderr
    assert "10 runs executed" in cp.stdout
    raw = _csv(tmp_path / "b" / "tables" / "heldout-quick_heldout_raw.csv")
    assert {r["method"] for r in raw} == {LP} and len(raw) == 10
    sc = instance_scenario("nyc", "S2", 12)
    moved = run_method(sc, "first-job-wait", semantics="online", reposition="lp")
    plain = run_method(sc, "first-job-wait", semantics="online")
    (got,) = [r for r in raw if r["scenario_seed"] == "12"]
    assert float(got["mean_wait_min"]) == pytest.approx(float(moved.mean_wait_min))
    assert float(moved.mean_wait_min) != float(plain.mean_wait_min)
    assert float(got["empty_per_served_s"]) == pytest.approx(moved.metrics["empty_per_served_s"])
    report = (tmp_path / "b" / "report.md").read_text()
    assert "| First-job wait (manual yardstick) + rebalancing LP | 10 |" in report
