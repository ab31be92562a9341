"""`modevolve prompt show|list` through typer's test runner."""

from __future__ import annotations

import json

from typer.testing import CliRunner

from modevolve.cli.prompt import prompt_app
from modevolve.objective_code import parse_answer
from modevolve.prompts import TOKEN_ESTIMATE_LABEL, build_prompt
from modevolve.sim import PlanningState

runner = CliRunner()


def test_show_prints_the_prompt(nyc_s2_step0: PlanningState) -> None:
    res = runner.invoke(prompt_app, ["show", "--city", "nyc", "--scenario", "S2", "--step", "0"])
    assert res.exit_code == 0, res.output
    prompt = build_prompt(nyc_s2_step0)
    text, tokens = res.output.split(f"\n=== {TOKEN_ESTIMATE_LABEL} ===\n")
    assert text == prompt.text()
    rows = dict(line.split() for line in tokens.splitlines())
    estimates = prompt.token_estimates()
    assert list(rows) == [*prompt.blocks, "total"]
    assert {k: int(v) for k, v in rows.items() if k != "total"} == estimates
    assert int(rows["total"]) == sum(estimates.values())


def test_show_w2_uses_the_default_parent_and_json() -> None:
    args = ["show", "--step", "1", "--operator", "W2", "--composition", "sys+geo+data", "--json"]
    res = runner.invoke(prompt_app, args)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["blocks"] == ["sys", "geo", "data", "dyn", "parent", "W2", "format"]
    user = doc["messages"][1]["content"]
    assert "Fitness of the parent: unknown" in user and "weights = [1, 1, 1, 100]" in user
    assert set(doc["tokens"]) == set(doc["blocks"]) and "no tokenizer" in doc["tokens_note"]
    assert "decision step 1 (time t = 300 s)" in user


def test_show_fitness_has_unit_and_scale() -> None:
    res = runner.invoke(prompt_app, ["show", "--operator", "W2", "--fitness", "11700"])
    assert res.exit_code == 0, res.output
    want = "total passenger wait 11700 s over 65 passengers (mean 3.00 min); lower is better"
    assert want in res.output


def test_show_offline_answer() -> None:
    res = runner.invoke(prompt_app, ["show", "--operator", "W3", "--offline-answer"])
    assert res.exit_code == 0, res.output
    answer = res.output.split("=== answer (offline proposer (no LLM)) ===\n", 1)[1]
    parse_answer(answer)


def test_errors_are_one_line() -> None:
    res = runner.invoke(prompt_app, ["show", "--step", "9"])
    assert res.exit_code == 2 and "no decision at step 9" in res.output
    res = runner.invoke(prompt_app, ["show", "--composition", "sys"])
    assert res.exit_code == 2 and "unknown composition" in res.output


def test_list() -> None:
    res = runner.invoke(prompt_app, ["list"])
    assert res.exit_code == 0 and "sys+geo+model+restriction (default)" in res.output
