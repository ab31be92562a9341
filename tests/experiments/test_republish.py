"""`modevolve results --method M`: M's rows of results/ (CSV tables, report rows, README tables)
are recomputed from M's runs alone; every other row stays as committed, and meta.json and
results/COMMANDS.md record which rows were recomputed, by which command, at which commit, on
what."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from modevolve.evolve.executor import LocalExecutor
from modevolve.experiments import suites as suites_mod
from modevolve.experiments.publish import publish, run_all
from modevolve.experiments.republish import merge_csv, merge_report, republish_rows, selected
from modevolve.experiments.suites import RunSpec, Suite

SCRIPT = Path(sys.executable).with_name("modevolve")
METHODS = ("default", "greedy", "distance")


def _build(quick: bool, proposer: str) -> list[RunSpec]:
    return [RunSpec(m, "nyc", "P12_C6_T600", seed) for m in METHODS for seed in (1, 2)]


ROWS = Suite("rows", 1, "table", "Rows table", "Three methods, two seeds.", "same", _build)


@pytest.fixture
def rows_suite(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setitem(suites_mod.SUITES, "rows", ROWS)
    return "rows"


def _corrupt(path: Path, method: str, label: str) -> None:
    """Overwrite `method`'s mean in the CSV and its row in the report with a false 99.00."""
    lines = path.read_text().splitlines(keepends=True)
    out = []
    for line in lines:
        cells = line.split(",")
        if cells[1] == method:
            cells[5] = "99.0"
        out.append(",".join(cells))
    path.write_text("".join(out))
    report = path.parent.parent / "report.md"
    text = report.read_text().splitlines()
    text = [
        ln.replace(ln.split("|")[3], " 99.00 ")
        if f"| {label} |" in ln and ln.count("|") > 3
        else ln
        for ln in text
    ]
    report.write_text("\n".join(text) + "\n")


def test_only_the_named_methods_rows_are_recomputed(tmp_path: Path, rows_suite: str) -> None:
    full, part, out = tmp_path / "full", tmp_path / "part", tmp_path / "results"
    run_all(full, LocalExecutor("serial"), [rows_suite], progress=False)
    publish(full, out, [rows_suite])
    committed = (out / "tables" / "rows_main.csv").read_text()
    _corrupt(out / "tables" / "rows_main.csv", "greedy", "Greedy nearest taxi")
    _corrupt(out / "tables" / "rows_main.csv", "distance", "Distance")

    outcomes = run_all(
        part, LocalExecutor("serial"), [rows_suite], progress=False, methods=selected(["greedy"])
    )
    assert {r.split("_")[0] for r in outcomes[rows_suite].executed} == {"greedy", "default"}
    republish_rows(part, out, [rows_suite], ["greedy"], command="modevolve results ...")

    rows = {
        ln.split(",")[1]: ln for ln in (out / "tables" / "rows_main.csv").read_text().splitlines()
    }
    want = {ln.split(",")[1]: ln for ln in committed.splitlines()}
    assert rows["greedy"] == want["greedy"]  # recomputed: the true value again
    assert ",99.0," in rows["distance"]  # not named: left as it was (here: our false value)
    report = (out / "report.md").read_text()
    assert "| Beyond the paper | Greedy nearest taxi | 99.00" not in report
    assert "| Manual objectives | Distance | 99.00 |" in report
    meta = json.loads((out / "meta.json").read_text())
    (rerun,) = meta["reruns"]
    assert rerun["methods"] == ["greedy"] and rerun["runs"] == 2
    assert rerun["provenance"]["numpy"] and rerun["provenance"]["simd"]["machine"]
    assert "tables/rows_main.csv" in rerun["files"]
    commands = (out / "COMMANDS.md").read_text()
    assert "## Rows recomputed since" in commands and "the rows of greedy" in commands
    assert "What the regression pins guarantee" in commands


def test_merge_csv_replaces_rows_in_place_and_refuses_a_missing_one(tmp_path: Path) -> None:
    head = "city,method,label,scenario,runs,mean_wait_min,std,status,paper\r\n"
    old = head + "nyc,a,A,S1,1,1.0,0.0,ok,\r\nnyc,b,B,S1,1,2.0,0.0,ok,\r\n"
    new = head + "nyc,b,B,S1,3,2.5,0.1,ok,\r\nnyc,a,A,S1,1,7.0,0.0,ok,\r\n"
    (tmp_path / "old.csv").write_text(old, newline="")
    (tmp_path / "new.csv").write_text(new, newline="")
    merged = merge_csv(tmp_path / "old.csv", tmp_path / "new.csv", ["b"])
    assert merged == head + "nyc,a,A,S1,1,1.0,0.0,ok,\r\nnyc,b,B,S1,3,2.5,0.1,ok,\r\n"
    (tmp_path / "new.csv").write_text(head, newline="")
    with pytest.raises(Exception, match="no row for b S1"):
        merge_csv(tmp_path / "old.csv", tmp_path / "new.csv", ["b"])


def test_merge_report_replaces_the_labelled_rows_of_the_same_section() -> None:
    old = "## T\n\n| Cat | M | S1 |\n|---|---|---|\n| X | A | 1.00 |\n| Y | B | **0.50** |\n"
    new = "## T\n\n| Cat | M | S1 |\n|---|---|---|\n| Y | B | **0.70 +- 0.01** |\n"
    assert merge_report(old, new, ["B"]) == old.replace("**0.50**", "0.70 +- 0.01")


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(SCRIPT), *args], cwd=cwd, capture_output=True, text=True)


def test_method_on_a_suite_without_rows_is_a_clear_error(tmp_path: Path) -> None:
    cp = _cli("results", "--suite", "seeds", "--method", "ours", "--no-run", cwd=tmp_path)
    assert cp.returncode == 2 and "has no per-method rows" in cp.stderr
    assert "Traceback" not in cp.stderr


def test_method_without_published_results_is_a_clear_error(tmp_path: Path) -> None:
    args = ("results", "--suite", "table1", "--method", "full-rl", "--no-run", "--out", "r")
    cp = _cli(*args, "--bench", "b", cwd=tmp_path)
    assert cp.returncode == 2, cp.stderr
    assert "no published results to update" in cp.stderr and "Traceback" not in cp.stderr


def test_bench_method_runs_only_that_methods_runs(tmp_path: Path) -> None:
    args = ("bench", "table1", "--quick", "--method", "default", "--out", "b", "--no-report")
    cp = _cli(*args, cwd=tmp_path)
    assert cp.returncode == 0, cp.stderr
    assert "3 runs executed" in cp.stdout
    runs = sorted(p.name.split("_")[0] for p in (tmp_path / "b" / "runs").glob("*.json"))
    assert runs == ["default"] * 3
    bad = _cli("bench", "table1", "--method", "nope", "--out", "b", cwd=tmp_path)
    assert bad.returncode == 2 and "has no runs of nope" in bad.stderr
