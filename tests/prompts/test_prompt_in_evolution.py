"""The prompts an evolution sends: the parent's fitness with its scale and its objective and
verdict per step, the feedback quoting the refused line; and the offline proposer's decisions do
not depend on the prompt text."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from modevolve.evolve import EvolveSettings, LocalExecutor, evolve
from modevolve.evolve import evaluate as evaluate_module
from modevolve.prompts import Prompt
from modevolve.proposers import OfflineProposer, Proposal, ProposalRequest
from modevolve.scenarios import make_scenario

BAD = (
    "def dynamic_obj_func(self):\n"
    "    cost1 = 0\n"
    "    x = self.model.addVar(vtype=GRB.BINARY)\n"
    "    self.model.setObjective(cost1, gb.GRB.MINIMIZE)"
)


class FirstStepRefused:
    """The offline proposer, except that every answer at step 0 is refused by the checker."""

    name = "offline"
    label = "offline proposer (no LLM), step 0 refused"

    def __init__(self) -> None:
        self.inner = OfflineProposer(0)

    def propose(self, req: ProposalRequest) -> Proposal:
        if req.step == 0:
            text = json.dumps({"obj_description": "adds a variable", "obj_code": BAD})
            return Proposal(text=text, proposer=self.label)
        return self.inner.propose(req)


@pytest.fixture(scope="module")
def small():
    return make_scenario("nyc", 24, 12, 900, seed=4)


def _individuals(run: Path) -> list[dict]:
    files = sorted((run / "individuals").glob("ind_*.json"))
    return [json.loads(p.read_text()) for p in files]


def test_parent_steps_and_feedback_reach_the_prompt(tmp_path: Path, small) -> None:
    settings = EvolveSettings(population=2, iterations=1, seed=3, hmcr=1.0)
    run = tmp_path / "run"
    evolve(small, FirstStepRefused(), settings, run, executor=LocalExecutor("serial"))
    inds = _individuals(run)
    quoted = "> 3 |     x = self.model.addVar(vtype=GRB.BINARY)"
    for ind in inds:
        step1 = next(s for s in ind["steps"] if s["step"] == 1)
        user = step1["messages"][1]["content"]
        assert "line 3: `self.model.addVar` is not allowed" in user
        assert quoted in user and "  2 |     cost1 = 0" in user
    children = [
        s for ind in inds if ind["generation"] == 1 for s in ind["steps"] if s["operator"] != "W1"
    ]
    assert children, "hmcr=1 makes every child of generation 1 refine a parent"
    for s in children:
        user = s["messages"][1]["content"]
        assert "total passenger wait " in user and " s over 24 passengers (mean " in user
        assert "### Step 0 (t = 0 s): refused (`self.model.addVar` is not allowed" in user
        assert "### Step 1 (t = 300 s): accepted" in user and "### Step 2 " in user


def test_offline_decisions_do_not_depend_on_the_prompt(
    tmp_path: Path, small, monkeypatch: pytest.MonkeyPatch
) -> None:
    settings = EvolveSettings(population=2, iterations=1, seed=5, hmcr=0.5)
    real = evolve(
        small, OfflineProposer(2), settings, tmp_path / "a", executor=LocalExecutor("serial")
    )
    build = evaluate_module.build_prompt

    def blank(*args, **kwargs) -> Prompt:
        p = build(*args, **kwargs)
        messages = [{"role": m["role"], "content": "-"} for m in p.messages]
        return Prompt(messages, p.blocks, p.operator, p.composition)

    monkeypatch.setattr(evaluate_module, "build_prompt", blank)
    other = evolve(
        small, OfflineProposer(2), settings, tmp_path / "b", executor=LocalExecutor("serial")
    )
    inds = _individuals(tmp_path / "a")
    assert any(s["operator"] != "W1" for i in inds for s in i["steps"])
    codes = [[s["objective_code"] for s in i["steps"]] for i in inds]
    assert codes == [
        [s["objective_code"] for s in i["steps"]] for i in _individuals(tmp_path / "b")
    ]
    assert [i.fitness for i in real.population] == [i.fitness for i in other.population]
