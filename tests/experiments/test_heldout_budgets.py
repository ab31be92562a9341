"""The held-out suite at another budget (issue 22: tables at the paper's budget and at 8x it):
`heldout-8x` and `bench heldout --budget N` share heldout's other runs, and the report sets each
method's two budgets side by side with Ours (best)'s rank and paired tests at each."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from modevolve.experiments.benchdir import BenchDir, load_bench
from modevolve.experiments.report_budgets import base_specs, budget_rows, render_budgets
from modevolve.experiments.report_cells import SuiteCtx
from modevolve.experiments.suites import (
    HELDOUT_BUDGET_FACTOR,
    HeldoutConfig,
    get_suite,
    heldout_at,
    heldout_runs,
)

SCRIPT = Path(sys.executable).with_name("modevolve")


def test_8x_suite_shares_heldout_runs_but_its_searches() -> None:
    base = get_suite("heldout").runs(quick=True)
    big = get_suite("heldout-8x").runs(quick=True)
    assert HELDOUT_BUDGET_FACTOR == 8
    assert {s.budget for s in base if s.sets} == {55}
    assert {s.budget for s in big if s.sets} == {440}
    fixed = {s.run_id for s in big if s.sets is None and s.source is None}
    assert fixed == {s.run_id for s in base if s.sets is None and s.source is None}
    assert len(fixed) == 10 * 2 * (8 + 3)  # 8 methods and 3 repositioning rows, no search
    policies = {s.run_id for s in big if s.source is not None}
    assert len(policies) == 10 * 2 * 3 and not policies & {s.run_id for s in base}
    assert not {s.run_id for s in big if s.sets} & {s.run_id for s in base}
    assert [s.run_id for s in base_specs(big)] == [s.run_id for s in base]
    assert [s.run_id for s in heldout_at(440).runs(quick=True)] == [s.run_id for s in big]
    assert heldout_at(16).name == "heldout-b16" and heldout_at(16).kind == "heldout-budgets"
    with pytest.raises(Exception, match="bad sets or budget"):
        heldout_at(3).runs()  # fewer simulations than training instances


def _write(root: Path, name: str, specs: list[Any], waits: dict[tuple[str, int, int], Any]) -> None:
    """Hand-made results: `waits[(method, budget, run)]` a search's {seed: wait},
    `waits[(method, 0, seed)]` a per-instance run's wait (absent: the run has no result)."""
    bd = BenchDir(root)
    manifest = {"suite": name, "version": 1, "kind": "heldout-budgets", "title": "t"}
    manifest |= {"description": "d", "quick": False, "proposer": "offline"}
    bd.write_manifest(name, {**manifest, "runs": [s.to_dict() for s in specs]})
    for s in specs:
        result: dict[str, Any] = {"run_id": s.run_id, "status": "ok", "method": s.method}
        if (s.method, s.budget or 0, s.run if s.sets else s.scenario_seed) not in waits:
            continue  # not run
        if s.sets is not None:
            test = waits[(s.method, s.budget, s.run)]
            mean = sum(test.values()) / len(test)
            result["metrics"] = {"mean_wait_min": mean}
            result["heldout"] = {
                "train_mean_wait_min": mean,
                "test_mean_wait_min": mean,
                "test_per_instance": [
                    {"scenario_seed": k, "mean_wait_min": v} for k, v in test.items()
                ],
                "evaluations": s.budget,
                "llm_calls": 0,
                "budget": s.budget,
            }
        else:
            result["metrics"] = {"mean_wait_min": waits[(s.method, 0, s.scenario_seed)]}
        bd.write_result(result)


def test_report_sets_both_budgets_side_by_side(tmp_path: Path) -> None:
    cfg = HeldoutConfig(
        cities=("nyc",),
        shapes=("S2",),
        semantics=("online",),
        train=(0,),
        validate=(),
        test=(10, 11, 12),
        budget=4,
        runs=1,
        methods=("ours-best", "eoh", "insertion"),
    )
    base = heldout_runs(cfg)
    big = heldout_runs(replace(cfg, budget=32))
    waits: dict[tuple[str, int, int], Any] = {
        ("ours-best", 4, 0): {10: 5.0, 11: 5.0, 12: 5.0},
        ("ours-best", 32, 0): {10: 1.0, 11: 2.0, 12: 3.0},
        ("eoh", 4, 0): {10: 4.0, 11: 4.0, 12: 4.0},
        ("eoh", 32, 0): {10: 4.0, 11: 4.0, 12: 4.5},
        **{("insertion", 0, k): 3.0 for k in (10, 11, 12)},
    }
    _write(tmp_path, "heldout", base, waits)
    _write(tmp_path, "heldout-b32", big, waits)
    b = load_bench(tmp_path)
    ctx = SuiteCtx(b, next(m for m in b.manifests if m["suite"] == "heldout-b32"), big)
    lines = render_budgets(ctx, base_b=4)
    text = "\n".join(lines)
    assert "budget 32 simulations" in text and "8x the paper's 4" in text
    assert "Ours (best) ranks 3 of 3 policies at budget 4 and 1 of 3 at budget 32" in text
    with b.dir.table_file("heldout-b32", "heldout_budgets").open() as fh:
        rows = {r["method"]: r for r in csv.DictReader(fh)}
    ours, eoh, ins = rows["ours-best"], rows["eoh"], rows["insertion"]
    assert (ours["budget_base"], ours["budget_8x"]) == ("4", "32")
    assert float(ours["mean_wait_base_min"]) == pytest.approx(5.0)
    assert float(ours["mean_wait_8x_min"]) == pytest.approx(2.0)
    assert float(ours["change_8x_minus_base_min"]) == pytest.approx(-3.0)
    assert float(ours["p_change"]) == pytest.approx(0.25)  # 3 differences of one sign
    assert float(eoh["change_8x_minus_base_min"]) == pytest.approx(0.5 / 3)
    assert float(eoh["diff_ours_best_minus_method_base_min"]) == pytest.approx(1.0)
    assert float(eoh["diff_ours_best_minus_method_8x_min"]) == pytest.approx(2.0 - 12.5 / 3)
    assert float(ins["change_8x_minus_base_min"]) == 0.0 and ins["p_change"] == ""
    assert float(ins["p_vs_ours_best_base"]) == pytest.approx(0.25)
    assert (ours["ours_best_rank_base"], ours["ours_best_rank_8x"]) == ("3", "1")


def test_report_marks_what_a_budget_lacks(tmp_path: Path) -> None:
    cfg = HeldoutConfig(
        cities=("nyc",), shapes=("S2",), semantics=("online",), train=(0,), validate=()
    )
    cfg = replace(cfg, test=(10, 11), budget=8, runs=1, methods=("ours-best", "eoh", "insertion"))
    big = heldout_runs(cfg)  # EoH at budget 8 not run
    only_base = heldout_runs(replace(cfg, budget=1, methods=("eoh",)))
    waits: dict[tuple[str, int, int], Any] = {
        ("ours-best", 8, 0): {10: 1.0, 11: 2.0},
        ("eoh", 1, 0): {10: 4.0, 11: 5.0},
        **{("insertion", 0, k): 3.0 for k in (10, 11)},
    }
    _write(tmp_path, "heldout-b8", big, waits)
    _write(tmp_path, "heldout", only_base, waits)
    b = load_bench(tmp_path)
    ctx = SuiteCtx(b, next(m for m in b.manifests if m["suite"] == "heldout-b8"), big)
    lines = render_budgets(ctx, base_b=1)
    assert any(line.startswith("| Ours (best) | - | 1.50 | - |") for line in lines)
    assert any(line.startswith("| EoH | 4.50 | - | - | - |") for line in lines)
    assert any("ranks - of 2 policies at budget 1 and 1 of 2 at budget 8" in x for x in lines)


@pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")
def test_bench_heldout_budget_runs_the_searches_at_that_budget(tmp_path: Path) -> None:
    cmd = [str(SCRIPT), "bench", "heldout", "--quick", "--budget", "5", "--out", "b"]
    cmd += ["--executor", "serial", "--method", "ours-best", "--method", "insertion"]
    cmd += ["--scenario", "S2", "--city", "nyc"]
    cp = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    assert cp.returncode == 0, cp.stderr
    assert "13 runs executed" in cp.stdout  # 3 searches + insertion on 10 test instances
    out = tmp_path / "b"
    manifest = json.loads((out / "suites" / "heldout-b5-quick.json").read_text())
    assert manifest["kind"] == "heldout-budgets"
    with (out / "tables" / "heldout-b5-quick_heldout_raw.csv").open() as fh:
        raw = list(csv.DictReader(fh))
    ours = [r for r in raw if r["method"] == "ours-best"]
    assert len(ours) == 3 * 10 and {r["budget"] for r in ours} == {"5"}
    with (out / "tables" / "heldout-b5-quick_heldout_budgets.csv").open() as fh:
        rows = {r["method"]: r for r in csv.DictReader(fh)}
    assert rows["ours-best"]["budget_8x"] == "5" and rows["ours-best"]["mean_wait_base_min"] == ""
    assert "budget 55 vs 5" in (out / "report.md").read_text()
    assert (out / "tables" / "heldout-b5-quick_heldout_budgets.csv").exists()
    bad = subprocess.run(
        [str(SCRIPT), "bench", "table1", "--budget", "5", "--out", "c"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert bad.returncode != 0 and "only the heldout suite" in bad.stdout + bad.stderr


def test_a_search_policy_with_repositioning_gets_a_change_test_shared_runs_do_not() -> None:
    seeds = range(10, 16)
    base = {
        "ours-best": {k: 3.0 + 0.1 * k for k in seeds},
        "ours-best+reposition-lp": {k: 2.0 + 0.1 * k for k in seeds},
        "first-job-wait+reposition-lp": {k: 2.5 for k in seeds},
    }
    big = {m: dict(v) for m, v in base.items()}
    big["ours-best+reposition-lp"] = {k: 2.3 + 0.1 * k for k in seeds}
    rows = {r.method: r for r in budget_rows(base, big, ("nyc", "S2", "online"))}
    assert rows["ours-best+reposition-lp"].p_change == pytest.approx(0.03125)
    assert rows["ours-best"].p_change == 1.0  # a search: tested even when nothing moved
    assert rows["first-job-wait+reposition-lp"].p_change is None  # the same runs at both
