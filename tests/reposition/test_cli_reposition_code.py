"""`simulate --reposition FILE` and `evolve --reposition evolved`, run as a user runs them (the
installed console script)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(sys.executable).with_name("modevolve")
S2 = ["--city", "nyc", "--scenario", "S2", "--semantics", "online"]
FJW = ["--objective", "first-job-wait"]
SMALL = ["--city", "nyc", "--scenario", "P20_C10_T300", "--semantics", "online"]
EVOLVE = [*SMALL, "--proposer", "offline", "--population", "3", "--iterations", "1"]
SEED = "def reposition_cost(self, i, j):\n    return self.distMatrix[i][j]\n"

pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="console script not installed")


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "COLUMNS": "120"}
    return subprocess.run(
        [str(SCRIPT), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


def summary(tmp_path: Path, name: str, *args: str) -> tuple[dict, str]:
    out = tmp_path / f"{name}.json"
    proc = run("simulate", *args, "--json", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(out.read_text()), proc.stdout


def one_line_error(proc: subprocess.CompletedProcess[str]) -> str:
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [s for s in proc.stderr.strip().splitlines() if not s.startswith("simulating: ")]
    assert len(lines) == 1, proc.stderr
    return lines[0]


def test_a_travel_time_file_is_the_lp_policy(tmp_path: Path) -> None:
    (tmp_path / "travel.py").write_text(SEED)
    lp, _ = summary(tmp_path, "lp", *S2, *FJW, "--reposition", "lp")
    code, out = summary(tmp_path, "code", *S2, *FJW, "--reposition", "travel.py")
    assert code["method"].endswith("+reposition-code") and code["reposition"] == "travel.py"
    for key in ("total_wait_s", "reposition_moves", "reposition_s", "vehicle_empty_s"):
        assert code[key] == lp[key], key
    assert code["reposition_moves"] > 0 and "repositioning moves" in out


def test_the_file_decides_the_moves(tmp_path: Path) -> None:
    never = "def reposition_cost(self, i, j):\n    return self.shortfall + 1\n"
    (tmp_path / "never.py").write_text(never)
    near = "def reposition_cost(self, i, j):\n    tt = self.distMatrix[i][j]\n"
    near += "    return tt if tt < 400 else self.shortfall + 1\n"
    (tmp_path / "near.py").write_text(near)
    res, _ = summary(tmp_path, "never", *S2, *FJW, "--reposition", "never.py")
    assert res["reposition_moves"] == 0
    lp, _ = summary(tmp_path, "lp", *S2, *FJW, "--reposition", "lp")
    short, _ = summary(tmp_path, "near", *S2, *FJW, "--reposition", "near.py")
    assert 0 < short["reposition_moves"] < lp["reposition_moves"]
    assert short["reposition_s"] / short["reposition_moves"] < 400


@pytest.mark.parametrize(
    ("code", "needle"),
    [
        ("import os\n" + SEED, "forbidden: line 1: import of `os` is not allowed"),
        (SEED.replace("self.distMatrix[i][j]", "self.taxi"), "`self.taxi` does not exist"),
        (SEED.replace("self.distMatrix[i][j]", "[i, j]"), "returned a list"),
        (SEED.replace("self.distMatrix[i][j]", "float('nan')"), "finite"),
        ("nothing to see", "extraction"),
    ],
)
def test_hostile_or_malformed_files_get_the_one_line_verdict(
    tmp_path: Path, code: str, needle: str
) -> None:
    (tmp_path / "bad.py").write_text(code)
    line = one_line_error(run("simulate", *S2, *FJW, "--reposition", "bad.py", cwd=tmp_path))
    assert "--reposition bad.py" in line and needle in line, line


def test_evolve_reposition_evolved_writes_a_replayable_best(tmp_path: Path) -> None:
    proc = run("evolve", *EVOLVE, "--reposition", "evolved", "--run-dir", "run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "first-job-wait + lp" in proc.stdout and "best repositioning objective" in proc.stdout
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["reposition"] == "evolved" and s["first_job_wait_lp_mean_wait_min"] > 0
    gene = tmp_path / "run" / "best" / "reposition.py"
    assert gene.read_text().startswith("def reposition_cost(self, i, j):")
    assert json.loads((tmp_path / "run" / "config.json").read_text())["reposition"] == "evolved"
    genes = {
        json.loads(f.read_text())["reposition"]
        for f in (tmp_path / "run" / "individuals").glob("*.json")
    }
    assert len(genes) > 1  # the library drew other genes beside the travel time
    replay, _ = summary(
        tmp_path, "replay", *SMALL, "--objective", "run/best/steps", "--reposition", str(gene)
    )
    assert replay["mean_wait_min"] == pytest.approx(s["best_mean_wait_min"], abs=1e-12)
    # The run's policy carries its repositioning gene: re-applied to its own instance it gives
    # the best's wait, and the summary says the gene was applied.
    policy, _ = summary(tmp_path, "policy", "--objective", "run")
    assert policy["reposition"] == "evolved" and policy["reposition_moves"] > 0
    assert policy["mean_wait_min"] == pytest.approx(s["best_mean_wait_min"], abs=1e-12)
    refused = run("simulate", "--objective", "run", "--reposition", "lp", cwd=tmp_path)
    assert "its reposition is evolved" in one_line_error(refused)


def test_evolve_without_the_flag_writes_what_it_always_did(tmp_path: Path) -> None:
    proc = run("evolve", *EVOLVE, "--run-dir", "run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "first-job-wait + lp" not in proc.stdout
    assert not (tmp_path / "run" / "best" / "reposition.py").exists()
    assert "reposition" not in json.loads((tmp_path / "run" / "config.json").read_text())
    assert "reposition" not in json.loads((tmp_path / "run" / "summary.json").read_text())
    for f in (tmp_path / "run" / "individuals").glob("*.json"):
        assert "reposition" not in json.loads(f.read_text())


def test_evolve_refuses_another_reposition(tmp_path: Path) -> None:
    line = one_line_error(run("evolve", *EVOLVE, "--reposition", "lp", cwd=tmp_path))
    assert "--reposition must be none or evolved" in line


def test_evolved_repositioning_on_instance_sets_is_a_policy(tmp_path: Path) -> None:
    """With training, validation and test sets the gene is scored on every training instance,
    and the run's policy (assignment genes + repositioning gene) applied by `simulate` to a test
    instance gives exactly the run's test score there."""
    held = ["--train-seeds", "0-1", "--validate-seeds", "2-3", "--test-seeds", "4-5"]
    sets = [*SMALL, "--proposer", "offline", "--population", "3", *held, "--budget", "8"]
    args = [*sets, "--reposition", "evolved", "--run-dir", "run"]
    proc = run("evolve", *args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["reposition"] == "evolved" and s["evaluations"] <= 8
    first = s["test_per_instance"][0]
    applied, _ = summary(
        tmp_path, "test", "--objective", "run", "--scenario-seed", str(first["scenario_seed"])
    )
    assert applied["reposition"] == "evolved" and applied["reposition_moves"] > 0
    assert applied["mean_wait_min"] == pytest.approx(first["mean_wait_min"], abs=1e-12)
    # The policy applies with its gene; an explicit `--reposition none` (or lp) contradicts it.
    for other in ("none", "lp"):
        line = one_line_error(
            run("simulate", "--objective", "run", "--reposition", other, cwd=tmp_path)
        )
        assert f"--reposition {other}: a policy applies as its run evolved it" in line
