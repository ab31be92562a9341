"""Behaviour pinned before the upper layers were redesigned (issue 17): the demo's summary, the
quick `table1` records and a replayed best objective must stay identical for the same seeds.

The pins live in `tests/data/regression/`; `python tests/test_regression_pins.py` rewrites them
(only when a change is meant to move a number, and say so in the commit), from an empty
trained-baseline cache as the tests run. Issue 21 rewrote them once: Full RL and RL-Seq were made
independent of the CPU (value grid, float64 policy on a grid), which moved the `full-rl_*` and
`rl-seq_*` entries of table1_quick.json and nothing else. What the pins do and do not guarantee
is said in results/COMMANDS.md.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.extras import available

PINS = Path(__file__).parent / "data" / "regression"
DEMO_KEYS = (
    "best_fitness",
    "best_mean_wait_min",
    "default_mean_wait_min",
    "first_job_wait_mean_wait_min",
    "best_individual",
    "evaluations",
    "error_rate",
    "errors_by_kind",
)
TABLE_METRICS = ("mean_wait_min", "total_wait_s", "max_wait_s", "n_served", "n_decisions")


def _modevolve() -> list[str]:
    exe = Path(sys.executable).with_name("modevolve")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "modevolve.cli"]


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COLUMNS": "120"}
    cp = subprocess.run(
        [*_modevolve(), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=900
    )
    assert cp.returncode == 0, cp.stdout[-2000:] + cp.stderr[-2000:]
    return cp


def demo_pins(tmp: Path) -> dict[str, Any]:
    """The demo's summary and the replay of its best objective (by `simulate --objective`)."""
    _run("demo", "--run-dir", str(tmp / "demo"), cwd=tmp)
    summary = json.loads((tmp / "demo" / "summary_cli.json").read_text())
    steps = tmp / "demo" / "best" / "steps"
    _run(
        "simulate",
        "--scenario",
        "S2",
        "--objective",
        str(steps),
        "--json",
        str(tmp / "r.json"),
        cwd=tmp,
    )
    replay = json.loads((tmp / "r.json").read_text())
    return {
        "summary": {k: summary.get(k) for k in DEMO_KEYS},
        "replay_total_wait_s": replay["total_wait_s"],
        "replay_mean_wait_min": replay["mean_wait_min"],
    }


def table1_pins(tmp: Path) -> dict[str, Any]:
    """Every run of `bench table1 --quick`: its status and metrics, by run id."""
    out = tmp / "bench"
    _run("bench", "table1", "--quick", "--out", str(out), "--workers", "2", cwd=tmp)
    pins = {}
    for path in sorted((out / "runs").glob("*.json")):
        r = json.loads(path.read_text())
        m = r.get("metrics", {})
        pins[r["run_id"]] = {"status": r["status"], **{k: m.get(k) for k in TABLE_METRICS}}
    return pins


def _load(name: str) -> Any:
    return json.loads((PINS / name).read_text())


def test_demo_summary_and_replay_are_pinned(tmp_path: Path) -> None:
    got = demo_pins(tmp_path)
    assert got == _load("demo.json")
    assert got["replay_total_wait_s"] == got["summary"]["best_fitness"]


@pytest.mark.slow
def test_quick_table1_records_are_pinned(tmp_path: Path) -> None:
    got = table1_pins(tmp_path)
    want = _load("table1_quick.json")
    if not available("torch"):  # the `rl` extra: RL-Seq runs are "missing"
        for run_id in want:
            if run_id.startswith("rl-seq_"):
                want[run_id] = {"status": "missing", **dict.fromkeys(TABLE_METRICS)}
    assert sorted(got) == sorted(want)
    assert {k: v for k, v in got.items() if v != want[k]} == {}


if __name__ == "__main__":
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        os.environ["MODEVOLVE_CACHE"] = str(Path(d) / "cache")  # cold, as in the test run
        PINS.mkdir(parents=True, exist_ok=True)
        (PINS / "demo.json").write_text(json.dumps(demo_pins(Path(d)), indent=1) + "\n")
        (PINS / "table1_quick.json").write_text(
            json.dumps(table1_pins(Path(d)), indent=1, sort_keys=True) + "\n"
        )
