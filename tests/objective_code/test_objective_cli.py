"""`modevolve objective check`: verdict, compiled-term summary, JSON output and exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from objective_direct import DATA
from typer.testing import CliRunner

from modevolve.cli.objective import objective_app

app = typer.Typer()
app.add_typer(objective_app, name="objective")
runner = CliRunner()


def test_check_prints_verdict_and_components() -> None:
    result = runner.invoke(app, ["objective", "check", str(DATA / "default_blueprint.json")])
    assert result.exit_code == 0, result.output
    assert "OK" in result.output and "80 taxis" in result.output
    row = next(line for line in result.output.splitlines() if "cost4" in line)
    assert "100" in row and "80" in row  # weight 100, one square per taxi


def test_check_json_reports_terms_and_weights() -> None:
    path = DATA / "sequential_chaining_python_fence.txt"
    result = runner.invoke(app, ["objective", "check", str(path), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    assert data["ok"] is True and data["error_kind"] is None
    assert data["format"] == "def_fenced" and data["context"]["taxis"] == 80
    assert [c["weight"] for c in data["components"]] == [10, 1, 0.5, 100, 2]
    assert data["summary"]["binary_products"] > 0 and data["summary"]["squares"] == 80
    assert any("import gurobipy" in n for n in data["notes"])


def test_refused_answer_exits_1_with_message(tmp_path: Path) -> None:
    bad = tmp_path / "bad.txt"
    bad.write_text("def dynamic_obj_func(self):\n    import os\n", encoding="utf-8")
    result = runner.invoke(app, ["objective", "check", str(bad), "--json"])
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert data["ok"] is False and data["error_kind"] == "forbidden" and data["line"] == 2
    result = runner.invoke(app, ["objective", "check", str(bad)])
    assert result.exit_code == 1 and "REFUSED" in result.output


def test_stdin_and_nonlinear_verdict() -> None:
    code = (
        "def dynamic_obj_func(self):\n"
        "    obj = gb.quicksum(max(self.y[v, p], 0) for v in self.taxi for p in self.passenger)\n"
        "    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n"
    )
    result = runner.invoke(app, ["objective", "check", "-", "--json"], input=code)
    assert result.exit_code == 1
    data = json.loads(result.output)
    assert data["error_kind"] == "nonlinear" and "gb.max_" in data["message"]


def test_missing_file_exits_2(tmp_path: Path) -> None:
    result = runner.invoke(app, ["objective", "check", str(tmp_path / "none.txt")])
    assert result.exit_code == 2 and "cannot read" in result.output
