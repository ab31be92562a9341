"""`modevolve bench`: list, run a (tiny) suite with a report, refuse bad options."""

from __future__ import annotations

from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from modevolve.cli import friendly
from modevolve.cli.bench import bench_cmd
from modevolve.experiments.suites import SUITES

from ._tiny import TINY

app = typer.Typer()


@app.callback()
def _root() -> None:
    """Test app with the bench command mounted as in modevolve.cli."""


app.command("bench")(friendly(bench_cmd))
runner = CliRunner()


def test_list() -> None:
    res = runner.invoke(app, ["bench", "--list"], env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    for name in SUITES:
        assert name in res.output


def test_run_and_report(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(SUITES, "tiny", TINY)
    args = ["bench", "tiny", "--out", str(tmp_path), "--executor", "serial"]
    res = runner.invoke(app, args)
    assert res.exit_code == 0, res.output
    assert "missing 2" in res.output and (tmp_path / "report.md").is_file()
    again = runner.invoke(app, [*args, "--no-report"])
    assert again.exit_code == 0 and "2 runs executed" in again.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["bench", "nope"], "unknown suite"),
        (["bench"], "name a suite"),
        (["bench", "table1", "--executor", "mpi"], "--executor must be one of"),
        (["bench", "table1", "--proposer", "gpt"], "proposer must be one of"),
    ],
)
def test_bad_options(tmp_path: Path, args: list[str], message: str) -> None:
    res = runner.invoke(app, [*args, "--out", str(tmp_path)])
    assert res.exit_code == 2 and message in res.output
