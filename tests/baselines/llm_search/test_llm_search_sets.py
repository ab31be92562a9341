"""FunSearch / EoH on instance sets: the training mean with the same instances for every
candidate, the budget in simulations of one training instance, validation picks, the test set
only scores; the saved policy re-applies the returned priority function."""

from __future__ import annotations

from pathlib import Path

import pytest

from modevolve.baselines.llm_search import OfflineSearchProposer, get_search, run_search
from modevolve.baselines.llm_search.factory import run_set_search
from modevolve.baselines.llm_search.policy import PriorityPolicy, load_policy, save_policy
from modevolve.baselines.llm_search.search import SimOptions
from modevolve.baselines.llm_search.sets import (
    QUERIES_PER_CANDIDATE,
    SetEvaluator,
    SetTask,
    set_waits,
)
from modevolve.cli.simulate_sets import POLICY_FILE, is_priority_policy
from modevolve.errors import ModevolveError
from modevolve.instance_sets import HELD_OUT_KEYS, VALIDATE_TOP, set_scenarios
from modevolve.scenarios import Scenario
from modevolve.sim import simulate

SHAPE = "P16_C5_T900"


def _sets(train: range, validate: range = range(0), test: range = range(0)) -> tuple:
    return tuple(set_scenarios("nyc", SHAPE, list(r)) for r in (train, validate, test))


@pytest.mark.parametrize("method", ["funsearch", "eoh"])
@pytest.mark.parametrize(("budget", "spent"), [(12, 12), (14, 12)])
def test_the_budget_is_simulations_of_one_training_instance(
    method: str, budget: int, spent: int
) -> None:
    train, _, _ = _sets(range(3))
    found = run_set_search(method, SetTask(train, budget=budget))
    assert found.evaluations == spent  # 3 instances per candidate: 4 candidates
    assert found.llm_calls <= QUERIES_PER_CANDIDATE * (budget // 3)
    assert found.summary()["budget"] == budget


def test_a_budget_below_one_candidate_is_refused() -> None:
    train, _, _ = _sets(range(3))
    with pytest.raises(ModevolveError, match="cannot score one candidate on 3"):
        SetTask(train, budget=2)


def test_every_candidate_is_scored_on_the_same_instances() -> None:
    train, _, _ = _sets(range(2))
    ev = SetEvaluator(SetTask(train, budget=10))
    sim: SimOptions = {"semantics": "paper"}
    result = get_search("eoh").run(  # type: ignore[call-arg]
        train[0],
        OfflineSearchProposer(0),
        seed=0,
        population=2,
        iterations=None,
        samples=None,
        sim=sim,
        evaluator=ev,
    )
    assert ev.evaluations == 10 and len(ev.scored) > 1
    for scored in ev.scored.values():  # the same instances, the same waits when re-simulated
        assert scored.waits == set_waits(scored.program, train, "paper", None, None)
    assert result.best_fitness == pytest.approx(min(s.mean for s in ev.scored.values()))


@pytest.mark.parametrize("method", ["funsearch", "eoh"])
def test_one_training_instance_without_budget_is_todays_search(
    small_nyc: Scenario, method: str
) -> None:
    plain = run_search(method, small_nyc, "offline", seed=1, population=2, iterations=2)
    sets = run_set_search(method, SetTask((small_nyc,)), seed=1, population=2, iterations=2)
    assert sets.search.best.code == plain.best.code
    assert sets.search.history == pytest.approx(plain.history, abs=1e-12)
    assert len(sets.search.samples) == len(plain.samples)


def test_validation_picks_and_the_test_set_never_does() -> None:
    train, validate, test = _sets(range(2), range(2, 4), range(4, 6))
    found = run_set_search("funsearch", SetTask(train, validate, test, budget=16))
    picked = found.candidates
    assert 1 < len(picked) <= VALIDATE_TOP
    best = min(picked, key=lambda c: c["validate_mean_wait_min"])
    assert found.summary()["validate_mean_wait_min"] == best["validate_mean_wait_min"]
    assert found.best.thought == best["thought"]
    other = run_set_search("funsearch", SetTask(train, validate, _sets(range(9, 12))[0], 16))
    assert other.best.code == found.best.code  # another test set: the same choice
    s = found.summary()
    assert set(HELD_OUT_KEYS) <= set(s)
    assert [r["scenario_seed"] for r in s["test_per_instance"]] == [4, 5]
    for row, sc in zip(s["test_per_instance"], test, strict=True):
        alone = simulate(sc, found.planner(), "paper").mean_wait_min
        assert row["mean_wait_min"] == alone
    assert s["validation_simulations"] == 2 * len(picked) and s["test_simulations"] == 2


def test_without_validation_the_best_training_score_is_returned() -> None:
    train, _, test = _sets(range(2), test=range(5, 7))
    found = run_set_search("eoh", SetTask(train, test=test, budget=10))
    assert found.best.code == found.search.best.code
    assert found.summary()["validate_mean_wait_min"] is None


def test_a_saved_policy_round_trips(tmp_path: Path) -> None:
    train, _, _ = _sets(range(2))
    found = run_set_search("eoh", SetTask(train, budget=6))
    policy = PriorityPolicy(
        found.best.code, found.best.thought, "paper", 300, "best-pair", "nyc", SHAPE, "eoh"
    )
    save_policy(tmp_path / "p", policy)
    assert is_priority_policy(str(tmp_path / "p")) and (tmp_path / "p" / POLICY_FILE).is_file()
    back = load_policy(tmp_path / "p")
    assert back.code == policy.code and back.planner().program.code == found.best.code
    (tmp_path / "p" / POLICY_FILE).write_text('{"kind": "priority-function", "code": "x"}')
    with pytest.raises(ModevolveError, match="lacks or mangles"):
        load_policy(tmp_path / "p")
