from __future__ import annotations

import json
from pathlib import Path

from typer.testing import CliRunner

from modevolve.cli import app

runner = CliRunner()


def test_simulate_writes_json(tmp_path: Path) -> None:
    out = tmp_path / "out.json"
    res = runner.invoke(
        app,
        [
            "simulate",
            "--city",
            "nyc",
            "--scenario",
            "S2",
            "--method",
            "greedy",
            "--semantics",
            "paper",
            "--json",
            str(out),
        ],
    )
    assert res.exit_code == 0, res.output
    m = json.loads(out.read_text())
    for key in (
        "mean_wait_s",
        "mean_wait_min",
        "median_wait_s",
        "p90_wait_s",
        "n_requests",
        "n_served",
        "wall_s",
    ):
        assert key in m
    assert m["n_requests"] == m["n_served"] == 65


def test_errors_are_one_line() -> None:
    res = runner.invoke(app, ["simulate", "--city", "atlantis"])
    assert res.exit_code == 2
    assert "unknown city 'atlantis'" in res.output


def test_scenario_make_and_simulate_dir(tmp_path: Path) -> None:
    d = tmp_path / "inst"
    res = runner.invoke(app, ["scenario", "make", str(d), "--city", "chicago", "--scenario", "S1"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(
        app,
        [
            "simulate",
            "--city",
            "chicago",
            "--scenario",
            str(d),
            "--method",
            "greedy",
            "--semantics",
            "online",
        ],
    )
    assert res.exit_code == 0, res.output
    assert "35 / 35" in res.output


def test_city_show() -> None:
    res = runner.invoke(app, ["city", "show", "chicago"])
    assert res.exit_code == 0
    assert "Loop" in res.output


def test_entry_point_turns_subcommand_errors_into_one_line(monkeypatch, capsys) -> None:
    import pytest

    from modevolve.cli import main

    monkeypatch.setattr("sys.argv", ["modevolve", "data", "compare", "/nonexistent", "nyc"])
    with pytest.raises(SystemExit) as exc:
        main()
    assert exc.value.code == 2
    assert "unknown city '/nonexistent'" in capsys.readouterr().err


def test_lazy_command_listing_matches_each_command() -> None:
    """`modevolve --help` lists the commands before importing them: each listed help text is
    the first paragraph of the command's own help, and each command loads under its name."""
    from modevolve.cli.root import COMMANDS

    for name, lazy in COMMANDS.items():
        cmd = lazy.load(name)
        assert cmd.name == name
        own = " ".join((cmd.help or "").split("\n\n")[0].split())
        assert own == lazy.help, name
