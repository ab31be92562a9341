"""Snapshots of the 3 compositions x 3 operators on NYC S2 step 0, and their block structure.

Regenerate with `MODEVOLVE_UPDATE_SNAPSHOTS=1 pytest tests/prompts`.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from modevolve.prompts import (
    BLOCK_MARKERS,
    COMPOSITIONS,
    DEFAULT_OBJECTIVE_CODE,
    DEFAULT_OBJECTIVE_DESCRIPTION,
    OPERATORS,
    ParentInfo,
    Prompt,
    build_prompt,
)
from modevolve.sim import PlanningState

SNAPSHOTS = Path(__file__).parent / "snapshots"
UPDATE = os.environ.get("MODEVOLVE_UPDATE_SNAPSHOTS") == "1"
CASES = [(c, o) for c in COMPOSITIONS for o in OPERATORS]
PARENT = ParentInfo(DEFAULT_OBJECTIVE_CODE, None, DEFAULT_OBJECTIVE_DESCRIPTION)


def _prompt(state: PlanningState, composition: str, operator: str) -> Prompt:
    parent = PARENT if operator != "W1" else None
    return build_prompt(state, composition=composition, operator=operator, parent=parent)


def _expected_blocks(composition: str, operator: str) -> tuple[str, ...]:
    parent = ("parent",) if operator != "W1" else ()
    return (*COMPOSITIONS[composition], "dyn", *parent, operator, "format")


@pytest.mark.parametrize(("composition", "operator"), CASES)
def test_snapshot(nyc_s2_step0: PlanningState, composition: str, operator: str) -> None:
    text = _prompt(nyc_s2_step0, composition, operator).text()
    path = SNAPSHOTS / f"nyc_S2_step0_{composition}_{operator}.txt"
    if UPDATE or not path.exists():
        if not UPDATE:
            pytest.fail(f"missing snapshot {path.name}; run with MODEVOLVE_UPDATE_SNAPSHOTS=1")
        path.write_text(text, encoding="utf-8")
    assert text == path.read_text(encoding="utf-8"), (
        f"{path.name} changed; if intended, rerun with MODEVOLVE_UPDATE_SNAPSHOTS=1"
    )


@pytest.mark.parametrize(("composition", "operator"), CASES)
def test_exactly_the_listed_blocks(
    nyc_s2_step0: PlanningState, composition: str, operator: str
) -> None:
    prompt = _prompt(nyc_s2_step0, composition, operator)
    expected = _expected_blocks(composition, operator)
    assert prompt.blocks == expected
    text = prompt.text()
    for name, marker in BLOCK_MARKERS.items():
        count = text.count(f"## {marker} ")
        assert count == (1 if name in expected else 0), (name, count)
    # blocks appear in the order listed; P_sys alone is the system message
    starts = [text.index(f"## {BLOCK_MARKERS[b]} ") for b in expected]
    assert starts == sorted(starts)
    assert [m["role"] for m in prompt.messages] == ["system", "user"]
    assert prompt.system.startswith("## [P_sys]")
    assert "[P_sys]" not in prompt.user


def test_composition_contents(nyc_s2_step0: PlanningState) -> None:
    data = _prompt(nyc_s2_step0, "sys+geo+data", "W1").user
    model = _prompt(nyc_s2_step0, "sys+geo+model", "W1").user
    full = _prompt(nyc_s2_step0, "sys+geo+model+restriction", "W1").user
    assert "class FirstLevelAssignment" not in data and "weights = [1, 1, 1, 100]" not in data
    assert "Generation protocol" not in data and "Expression construction rules" not in data
    assert "self.taxi: dict" in data  # argument formats only
    assert "class FirstLevelAssignment" in model and "weights = [1, 1, 1, 100]" in model
    assert "Generation protocol" not in model and "Admissible components" not in model
    for needle in (
        "Admissible components",
        "Costs stored in list costs (1-5 elements)",
        "Never multiply Gurobi variables with Gurobi expressions",
        "Never use Python if/else with Gurobi variables/expressions",
        "[Proper Gurobi expression]",
    ):
        assert needle in full


def test_operator_contents(nyc_s2_step0: PlanningState) -> None:
    w1 = _prompt(nyc_s2_step0, "sys+geo+model+restriction", "W1").user
    w2 = _prompt(nyc_s2_step0, "sys+geo+model+restriction", "W2").user
    w3 = _prompt(nyc_s2_step0, "sys+geo+model+restriction", "W3").user
    assert "Please generate a new objective for first-level assignment model." in w1
    assert "Develop an improved objective function by" in w2
    for item in ("Temporal alignment", "Resource weighting", "Maintain 50% legacy"):
        assert item in w2 and item not in w3
    assert "Reinvent the objective function from the previous run by" not in w2
    assert "Reinvent the objective function from the previous run" in w3
    for item in ("expected second-level waiting", "Multi-horizon", "Dynamic weight adaptation"):
        assert item in w3 and item not in w2
    assert "Fitness of the parent" not in w1 and "cost4 = " not in w1.split("[P_dyn]")[1]
    assert "Fitness of the parent: unknown (not evaluated); lower is better." in w2


def test_snapshot_parent_steps_and_feedback() -> None:
    """A W2 prompt at NYC S2 step 1 with a parent's two steps (one refused) and feedback."""
    from modevolve.prompts import Feedback, ParentStep, state_at_step
    from modevolve.scenarios import suite_scenario

    state = state_at_step(suite_scenario("nyc", "S2"), 1)
    refused = "def dynamic_obj_func(self):\n    x = self.model.addVar(vtype=GRB.BINARY)\n"
    steps = (
        ParentStep(0, 0, True, DEFAULT_OBJECTIVE_CODE, DEFAULT_OBJECTIVE_DESCRIPTION),
        ParentStep(1, 300, False, refused, "", "`self.model.addVar` is not allowed"),
    )
    parent = ParentInfo(
        DEFAULT_OBJECTIVE_CODE, 11700.0, DEFAULT_OBJECTIVE_DESCRIPTION, 65, 3.0, steps
    )
    feedback = Feedback("`self.model.addVar` is not allowed", 2, refused)
    text = build_prompt(state, operator="W2", parent=parent, feedback=feedback).text()
    path = SNAPSHOTS / "nyc_S2_step1_W2_parent_steps_feedback.txt"
    if UPDATE:
        path.write_text(text, encoding="utf-8")
    assert path.exists(), f"missing snapshot {path.name}; run with MODEVOLVE_UPDATE_SNAPSHOTS=1"
    assert text == path.read_text(encoding="utf-8"), (
        f"{path.name} changed; if intended, rerun with MODEVOLVE_UPDATE_SNAPSHOTS=1"
    )
