"""`modevolve results` as a user runs it: suites into a bench directory, then `results/`."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(sys.executable).with_name("modevolve")


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(SCRIPT), *args], cwd=cwd, capture_output=True, text=True, timeout=600
    )


def test_results_runs_publishes_and_resumes(tmp_path: Path) -> None:
    args = ("results", "--quick", "--suite", "query-mechanism", "--bench", "b", "--out", "r")
    first = _run(*args, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert "2 runs executed, 0 already done" in first.stdout
    out = tmp_path / "r"
    report = (out / "report.md").read_text()
    assert "open-loop vs closed-loop" in report and "2/2 runs done" in report
    assert (out / "tables" / "query-mechanism-quick_query.csv").is_file()
    assert (out / "figures" / "query-mechanism-quick_convergence.png").stat().st_size > 1000
    meta = json.loads((out / "meta.json").read_text())
    suite = meta["suites"]["query-mechanism"]
    assert suite["status"] == {"ok": 2} and suite["sessions"] == 1 and suite["wall_s"] > 0
    assert meta["budget"] == "quick" and meta["package_version"]
    assert "modevolve results" in (out / "COMMANDS.md").read_text()
    assert not (out / "runs").exists()  # run data stays in the bench directory

    again = _run(*args, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert "0 runs executed, 2 already done" in again.stdout
    meta2 = json.loads((out / "meta.json").read_text())
    assert meta2["suites"]["query-mechanism"]["sessions"] == 1  # nothing ran: no session


def test_results_without_runs_is_a_clear_error(tmp_path: Path) -> None:
    cp = _run("results", "--no-run", "--bench", "empty", "--out", "r", cwd=tmp_path)
    assert cp.returncode == 2
    assert cp.stderr.startswith("error:") and "no suites" in cp.stderr
    assert "Traceback" not in cp.stderr


def test_results_unknown_suite_is_a_clear_error(tmp_path: Path) -> None:
    cp = _run("results", "--suite", "tabel1", "--bench", "b", cwd=tmp_path)
    assert cp.returncode == 2 and "tabel1" in cp.stderr and "table1" in cp.stderr
    assert not (tmp_path / "b" / "runs").exists()
