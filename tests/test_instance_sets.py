"""Instance sets: seed ranges, disjoint sets, the instances a scenario seed draws, the budget."""

from __future__ import annotations

import pytest

from modevolve.errors import ModevolveError
from modevolve.instance_sets import (
    HELD_OUT_KEYS,
    InstanceSets,
    affordable,
    held_out_summary,
    instance_scenario,
    parse_seed_range,
)
from modevolve.scenarios import make_scenario, suite_scenario


def test_seed_ranges() -> None:
    assert parse_seed_range("0-4") == (0, 1, 2, 3, 4)
    assert parse_seed_range("7") == (7,)
    assert parse_seed_range("0-4,9") == (0, 1, 2, 3, 4, 9)
    assert parse_seed_range(" 3 , 1-2 ") == (3, 1, 2)


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("", "no empty parts"),
        ("1,,2", "no empty parts"),
        ("a-b", "'a-b' is not a seed"),
        ("-3", "is not a seed"),
        ("4-2", "runs backwards"),
        ("0-3,2", "seed(s) 2 given more than once"),
        ("99999999999", "seeds are 0 to"),
        ("0-20000", "at most 10,000"),
    ],
)
def test_bad_seed_ranges_name_the_option(text: str, needle: str) -> None:
    with pytest.raises(ModevolveError, match="--train-seeds") as e:
        parse_seed_range(text, "--train-seeds")
    assert needle in str(e.value)


def test_sets_are_disjoint_and_need_a_training_set() -> None:
    sets = InstanceSets.from_options("0-4", "5-9", "20")
    assert sets.train == (0, 1, 2, 3, 4) and sets.validate == (5, 6, 7, 8, 9)
    assert [t.scenario_seed for t in sets.training()] == [0, 1, 2, 3, 4]
    assert not InstanceSets.from_options(None).active
    with pytest.raises(ModevolveError, match=r"--train-seeds and --test-seeds share .* 4"):
        InstanceSets.from_options("0-4", None, "4-6")
    with pytest.raises(ModevolveError, match="need --train-seeds"):
        InstanceSets.from_options(None, "5-9")


def test_a_scenario_seed_draws_the_generator_s_instance_of_the_shape() -> None:
    drawn = instance_scenario("nyc", "S2", 3)
    same = make_scenario("nyc", 65, 80, 600, seed=3)
    assert drawn.requests == same.requests and drawn.vehicles == same.vehicles
    assert drawn.label == "P65_C80_T600" and drawn.seed == 3
    assert instance_scenario("nyc", "P65_C80_T600", 3).requests == same.requests
    assert drawn.requests != suite_scenario("nyc", "S2").requests  # not the released one
    assert instance_scenario("nyc", "S2", 4).requests != same.requests
    with pytest.raises(ModevolveError, match="not of an instance folder"):
        instance_scenario("nyc", "some/folder", 1)


def test_budget_and_summary_keys() -> None:
    assert affordable(55, 5) == 11 and affordable(54, 5) == 10
    with pytest.raises(ModevolveError, match="--budget 4 cannot score one candidate on 5"):
        affordable(4, 5)
    s = held_out_summary(train=[1.0, 2.0], test={20: 3.0, 21: 5.0}, evaluations=10, llm_calls=0)
    assert tuple(s) == HELD_OUT_KEYS
    assert s["train_mean_wait_min"] == 1.5 and s["validate_mean_wait_min"] is None
    assert s["test_mean_wait_min"] == 4.0
    assert s["test_per_instance"][0] == {"scenario_seed": 20, "mean_wait_min": 3.0}


def test_mean_waits_runs_a_fresh_planner_on_each_instance() -> None:
    from modevolve.dispatch.objectives import manual_objective
    from modevolve.dispatch.two_level import TwoLevelDispatcher
    from modevolve.instance_sets import mean_waits, set_scenarios
    from modevolve.registry import run_method

    scenarios = set_scenarios("nyc", "P20_C10_T300", (1, 2))
    made = []

    def fresh(sc):  # type: ignore[no-untyped-def]
        made.append(sc.seed)
        return TwoLevelDispatcher(manual_objective("first-job-wait"))

    waits = mean_waits(scenarios, fresh, "online")
    assert made == [1, 2]
    assert waits == tuple(
        run_method(sc, "two-level", semantics="online", objective="first-job-wait").mean_wait_min
        for sc in scenarios
    )
