"""`modevolve simulate --reposition`, run as a user runs it (the installed console script)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).with_name("modevolve")
S2 = ["--city", "nyc", "--scenario", "S2", "--semantics", "online"]

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COLUMNS": "100"}
    return subprocess.run(
        [str(SCRIPT), "simulate", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def summary(tmp_path: Path, name: str, *args: str) -> tuple[dict, str]:
    out = tmp_path / f"{name}.json"
    proc = run(*args, "--json", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(out.read_text()), proc.stdout


def test_lp_moves_taxis_and_cuts_the_wait(tmp_path: Path) -> None:
    fjw = ["--objective", "first-job-wait"]
    none, none_out = summary(tmp_path, "none", *S2, *fjw)
    lp, lp_out = summary(tmp_path, "lp", *S2, *fjw, "--reposition", "lp")
    assert none["reposition_moves"] == 0 and none["reposition_s"] == 0
    assert "reposition" not in none and "repositioning moves" not in none_out
    assert lp["reposition"] == "lp" and lp["method"].endswith("+reposition-lp")
    assert lp["reposition_moves"] > 0 and lp["reposition_s"] > 0
    assert lp["vehicle_empty_s"] > none["vehicle_empty_s"]
    assert lp["empty_per_served_s"] == pytest.approx(lp["vehicle_empty_s"] / lp["n_served"])
    assert lp["mean_wait_min"] < 0.85 * none["mean_wait_min"]
    assert "repositioning moves" in lp_out and "empty driving per served" in lp_out


def test_lookahead_composes_with_another_method(tmp_path: Path) -> None:
    res, _ = summary(tmp_path, "greedy", *S2, "--method", "greedy", "--reposition", "lookahead")
    assert res["method"] == "greedy+reposition-lookahead" and res["reposition_moves"] > 0
    assert res["n_served"] == res["n_requests"]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--reposition", "everywhere"], "--reposition must be one of none, lp, lookahead"),
        (["--method", "clairvoyant", "--reposition", "lp"], "plans once"),
    ],
)
def test_bad_reposition_is_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    proc = run(*S2, *args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [s for s in proc.stderr.strip().splitlines() if not s.startswith("simulating: ")]
    assert len(lines) == 1 and needle in lines[0], proc.stderr
