"""`modevolve simulate --method funsearch|eoh` on instance sets with a budget, its saved policy
applied by `simulate --objective DIR` to other instances, run as a user runs them."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).with_name("modevolve")
pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")
SHAPE = "P16_C5_T900"


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("MODEVOLVE_LLM")}
    env["COLUMNS"] = "120"
    return subprocess.run(
        [str(SCRIPT), "simulate", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )


@pytest.mark.parametrize("method", ["funsearch", "eoh"])
def test_search_on_sets_then_apply_its_policy(tmp_path: Path, method: str) -> None:
    cp = _run(
        "--method", method, "--proposer", "offline", "--scenario", SHAPE,
        "--train-seeds", "0-1", "--validate-seeds", "2-3", "--test-seeds", "4-6",
        "--budget", "9", "--save-policy", "pol", "--json", "s.json",
        cwd=tmp_path,
    )  # fmt: skip
    assert cp.returncode == 0, cp.stderr
    assert "8 of 9 training simulations" in cp.stdout
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["evaluations"] == 8 and s["budget"] == 9 and s["llm_calls"] >= 3
    assert s["sets"] == {"train": [0, 1], "validate": [2, 3], "test": [4, 5, 6], "budget": 9}
    for key in ("train_mean_wait_min", "validate_mean_wait_min", "test_mean_wait_min"):
        assert isinstance(s[key], float)
    per = {r["scenario_seed"]: r["mean_wait_min"] for r in s["test_per_instance"]}
    assert sorted(per) == [4, 5, 6]
    assert s["test_mean_wait_min"] == pytest.approx(sum(per.values()) / 3)
    assert (tmp_path / "pol" / "priority-policy.json").is_file()
    assert "def priority" in (tmp_path / "pol" / "priority.py").read_text()
    for seed in (5, 6):
        ap = _run("--objective", "pol", "--scenario-seed", str(seed), "--json", f"{seed}.json",
                  cwd=tmp_path)  # fmt: skip
        assert ap.returncode == 0, ap.stderr
        applied = json.loads((tmp_path / f"{seed}.json").read_text())
        assert applied["mean_wait_min"] == per[seed]  # the test score is this very policy
        assert applied["policy_method"] == method and applied["scenario_seed"] == seed


def test_without_the_new_flags_the_search_summary_is_as_before(tmp_path: Path) -> None:
    cp = _run("--method", "funsearch", "--proposer", "offline", "--scenario", SHAPE,
              "--json", "s.json", cwd=tmp_path)  # fmt: skip
    assert cp.returncode == 0, cp.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert "train_mean_wait_min" not in s and "on this scenario" in cp.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--method", "greedy", "--train-seeds", "0-2"), "apply to a search method"),
        (("--method", "eoh", "--train-seeds", "0-2", "--budget", "2"), "cannot score one"),
        (("--method", "eoh", "--train-seeds", "0-2", "--test-seeds", "2-3"), "share scenario"),
        (("--objective", "pol", "--preset", "best"), "saved priority function"),
    ],
)
def test_bad_set_options_are_one_line_errors(
    tmp_path: Path, args: tuple[str, ...], message: str
) -> None:
    (tmp_path / "pol").mkdir()
    (tmp_path / "pol" / "priority-policy.json").write_text("{}")
    cp = _run("--scenario", SHAPE, *args, cwd=tmp_path)
    assert cp.returncode == 2, (cp.stdout, cp.stderr)
    assert message in cp.stderr and "Traceback" not in cp.stderr
