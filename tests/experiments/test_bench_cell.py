"""`modevolve bench SUITE --method M --scenario S --city C [--rerun]`: one cell of a suite, run
as a user runs it (the installed console script), and the runner's selection of a cell's runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from modevolve.evolve.executor import LocalExecutor
from modevolve.experiments.runner import run_suite, selected_runs
from modevolve.experiments.suites import RunFilter

from ._tiny import TINY, TRAIN

SCRIPT = Path(sys.executable).with_name("modevolve")
needs_script = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def _bench(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    cmd = [str(SCRIPT), "bench", "table1", "--out", "b", "--executor", "serial", *args]
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=300, check=False)


def _runs(root: Path) -> dict[str, dict[str, object]]:
    return {p.stem: json.loads(p.read_text()) for p in (root / "b" / "runs").glob("*.json")}


@needs_script
def test_bench_runs_one_cell_then_reruns_it(tmp_path: Path) -> None:
    cp = _bench("--method", "default", "--method", "greedy", "--scenario", "s1", cwd=tmp_path)
    assert cp.returncode == 0, cp.stderr
    assert "2 runs executed, 0 already done" in cp.stdout
    runs = _runs(tmp_path)
    assert sorted((r["method"], r["spec"]["scenario"]) for r in runs.values()) == [  # type: ignore[index]
        ("default", "S1"),
        ("greedy", "S1"),
    ]
    again = _bench("--method", "default", "--scenario", "S1", "--no-report", cwd=tmp_path)
    assert again.returncode == 0 and "0 runs executed, 1 already done" in again.stdout
    (run_id,) = [k for k, r in runs.items() if r["method"] == "default"]
    (greedy,) = [k for k, r in runs.items() if r["method"] == "greedy"]
    rerun = _bench(
        "--method",
        "default",
        "--scenario",
        "S1",
        "--city",
        "NYC",
        "--rerun",
        "--no-report",
        cwd=tmp_path,
    )
    assert rerun.returncode == 0 and "1 runs executed, 0 already done" in rerun.stdout
    after = _runs(tmp_path)
    assert after[run_id]["metrics"] == runs[run_id]["metrics"]  # deterministic
    assert set(after) == set(runs)
    assert after[run_id]["timing"] != runs[run_id]["timing"]  # run again, not skipped
    assert after[greedy]["timing"] == runs[greedy]["timing"]  # left alone


@needs_script
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--city", "chicago"), "--city: suite table1 has no runs of chicago"),
        (("--scenario", "S10"), "--scenario: suite table1 has no runs of S10"),
        (("--method", "nope"), "--method: suite table1 has no runs of nope"),
    ],
)
def test_bench_refuses_a_cell_the_suite_lacks(
    tmp_path: Path, args: tuple[str, ...], message: str
) -> None:
    cp = _bench(*args, cwd=tmp_path)
    assert cp.returncode == 2 and message in cp.stderr, cp.stderr
    assert "Traceback" not in cp.stderr and not (tmp_path / "b" / "runs").exists()


def test_a_selected_transfer_brings_its_source_run() -> None:
    specs = TINY.runs()
    chosen = RunFilter.of(methods=["transfer"])
    runs, ids = selected_runs(specs, chosen)
    assert {s.method for s in runs} == {"transfer", "ours"}
    assert TRAIN.run_id in {s.run_id for s in runs} and TRAIN.run_id not in ids
    assert ids == {s.run_id for s in specs if s.method == "transfer"}


def test_filter_matches_every_seed_of_a_shape_and_is_case_blind() -> None:
    f = RunFilter.of(scenarios=["p12_c6_t600"], cities=["NYC"])
    assert {s.scenario_seed for s in TINY.runs() if f(s)} == {1, 2, 3}
    with pytest.raises(Exception, match="no run with all of the options"):
        RunFilter.of(methods=["greedy"], scenarios=["P14_C6_T900"]).check("tiny", TINY.runs())


def test_rerun_repeats_only_the_selected_done_runs(tmp_path: Path) -> None:
    ex = LocalExecutor("serial", 1)
    only = RunFilter.of(methods=["greedy"])
    first = run_suite(TINY, tmp_path, ex, only=only, progress=False)
    assert sorted(first.executed) == sorted(s.run_id for s in TINY.runs() if s.method == "greedy")
    other = run_suite(TINY, tmp_path, ex, only=RunFilter.of(["distance"]), progress=False)
    again = run_suite(TINY, tmp_path, ex, only=only, rerun=True, progress=False)
    assert sorted(again.executed) == sorted(first.executed)
    assert not set(again.executed) & set(other.executed)
