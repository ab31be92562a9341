"""Level 1 in rounds (`dispatch/rounds.py`) and the `best` preset's exact replay."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from modevolve.dispatch.assignment import AssignmentSettings, solve_assignment
from modevolve.dispatch.objectives import LinearLoadObjective, manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.rounds import assign_in_rounds
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.evolve import EvolveSettings, evolve
from modevolve.proposers import OfflineProposer
from modevolve.registry import make_planner
from modevolve.scenarios import make_scenario, suite_scenario
from modevolve.sim import check_invariants, simulate

from ..conftest import tiny_city

PURE_WAIT = LinearLoadObjective("wait", {"first_job_wait": 1}, 0.0)


def tiny_problem() -> AssignmentProblem:
    """Two taxis at zone 0 and 2; three passengers that chain on the first taxi."""
    city = tiny_city()
    i64 = np.int64
    return AssignmentProblem(
        taxi_ids=np.array([10, 11], dtype=i64),
        start=np.array([0, 2], dtype=i64),
        available=np.array([0, 0], dtype=i64),
        passenger_ids=np.array([1, 2, 3], dtype=i64),
        origin=np.array([0, 1, 0], dtype=i64),
        destination=np.array([1, 0, 1], dtype=i64),
        request=np.array([0, 150, 900], dtype=i64),
        tt=city.tt,
        zone_ids=city.zone_ids,
    )


def test_rounds_reprice_on_updated_taxi_states() -> None:
    problem = tiny_problem()
    seen: list[AssignmentProblem] = []

    def solve(sub: AssignmentProblem):
        seen.append(sub)
        return solve_assignment(sub, PURE_WAIT, AssignmentSettings()), None

    res = assign_in_rounds(problem, solve)  # no linear costs: commits by reach time
    assert res.info["rounds"] == len(seen) == 2
    # round 1: taxi 0 gets passengers 1 and 3 and commits 1 (reached at 0, 3 only at 900);
    # taxi 1 commits passenger 2. Round 2 sees each taxi after its committed passenger: taxi 0
    # at zone index 1 free at 0 + TR[0][1] = 100, taxi 1 at zone index 0 free at
    # max(0 + TR[2][1], 150) + TR[1][0] = 250
    assert seen[1].passenger_ids.tolist() == [3]
    assert seen[1].start.tolist() == [1, 0] and seen[1].available.tolist() == [100, 250]
    assert res.taxi_of.tolist() == [0, 1, int(res.taxi_of[2])]


def test_every_passenger_committed_exactly_once() -> None:
    sc = make_scenario("chicago", 60, 12, 600, seed=3)
    res = simulate(sc, TwoLevelDispatcher(PURE_WAIT, level1_mode="rounds"))
    assert check_invariants(res) == []
    assert res.metrics["n_served"] == 60
    assert max(s["level1_rounds"] for s in res.steps) > 1


def test_rounds_equal_batch_when_each_taxi_takes_at_most_one() -> None:
    sc = suite_scenario("nyc", "S2")  # 80 taxis, batches of ~33: first-job-wait spreads them
    obj = manual_objective("first-job-wait")
    batch = simulate(sc, TwoLevelDispatcher(obj))
    rounds = simulate(sc, TwoLevelDispatcher(obj, level1_mode="rounds"))
    assert all(s["level1_rounds"] == 1 for s in rounds.steps)
    assert [r.vehicle for r in rounds.records] == [r.vehicle for r in batch.records]
    assert rounds.total_wait_s == batch.total_wait_s


def test_rounds_deterministic() -> None:
    sc = make_scenario("nyc", 80, 20, 900, seed=7)
    a, b = (simulate(sc, TwoLevelDispatcher(PURE_WAIT, level1_mode="rounds")) for _ in range(2))
    assert [(r.vehicle, r.pickup) for r in a.records] == [(r.vehicle, r.pickup) for r in b.records]


def test_unknown_mode_refused() -> None:
    with pytest.raises(ValueError, match="level1_mode"):
        TwoLevelDispatcher(level1_mode="chains")


def test_best_preset_records_and_replays_exactly(tmp_path: Path) -> None:
    sc = make_scenario("chicago", 40, 15, 600, seed=5)
    settings = EvolveSettings(population=2, iterations=1, seed=1, workers=1, preset="best")
    result = evolve(sc, OfflineProposer(1), settings, tmp_path / "run")
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["settings"]["preset"] == "best"
    planner = make_planner("two-level", objective=str(tmp_path / "run" / "best" / "steps"))
    assert planner.level1_mode == "rounds"
    replay = simulate(sc, planner)
    assert replay.total_wait_s == result.best.fitness


def test_preset_budget_defaults() -> None:
    assert EvolveSettings().population == 5 and EvolveSettings().iterations == 10
    best = EvolveSettings(preset="best")
    assert (best.population, best.iterations) != (5, 10)
    assert EvolveSettings(preset="best", population=3).population == 3


def test_rounds_prompt_block_documents_the_route_end() -> None:
    from modevolve.prompts import build_prompt, state_at_step
    from modevolve.prompts.blocks import ROUNDS_MODEL_NOTE

    state = state_at_step(suite_scenario("nyc", "S2"), 0)
    prompt = build_prompt(state, level1_mode="rounds")
    assert prompt.blocks.index("rounds") == prompt.blocks.index("dyn") - 1
    assert prompt.user == "\n\n".join(prompt.texts[1:])
    assert "planned route end" in prompt.user
    batch = build_prompt(state)
    assert "rounds" not in batch.blocks
    at = batch.blocks.index("dyn")  # the batch prompt, the rounds note spliced in before P_dyn
    assert prompt.texts == (*batch.texts[:at], ROUNDS_MODEL_NOTE, *batch.texts[at:])
    assert prompt.messages[0] == batch.messages[0]
