"""The blocks' contents: zones and matrix (P_geo), live state (P_dyn), parent, feedback, errors."""

from __future__ import annotations

import dataclasses

import pytest

from modevolve.cities import load_city
from modevolve.errors import DataError
from modevolve.prompts import (
    DEFAULT_OBJECTIVE_CODE,
    Feedback,
    ParentInfo,
    build_prompt,
    state_at_step,
)
from modevolve.prompts.blocks import dyn_block, geo_block
from modevolve.scenarios import suite_scenario
from modevolve.sim import PlanningState, VehicleView


def test_geo_lists_zones_and_matrix(nyc_s2_step0: PlanningState) -> None:
    city = nyc_s2_step0.city
    text = geo_block(nyc_s2_step0)
    for z, name in zip(city.zone_ids, city.zone_names, strict=True):
        assert f"{z} | {name}" in text
    rows = text.split("o\\d", 1)[1].splitlines()[1:]
    assert len(rows) == city.n_zones
    for i, row in enumerate(rows):
        cells = [int(x) for x in row.split()]
        assert cells[0] == city.zone_ids[i]
        assert cells[1:] == [int(x) for x in city.tt[i]]
    assert "seconds" in text


def test_geo_chicago() -> None:
    state = state_at_step(suite_scenario(load_city("chicago"), "S2"), 0)
    text = geo_block(state)
    assert "Chicago" in text and "Loop" in text


def test_dyn_has_every_taxi_and_passenger(nyc_s2_step0: PlanningState) -> None:
    text = dyn_block(nyc_s2_step0)
    for v in nyc_s2_step0.vehicles:
        assert f"\n{v.id},{v.zone},{v.available}\n" in text + "\n"
    for q in nyc_s2_step0.requests:
        assert f"\n{q.id},{q.origin},{q.destination},{q.time}" in text
    assert "decision step 0 (time t = 0 s)" in text


def test_dyn_counts_busy_taxis_and_replanned(nyc_s2_step0: PlanningState) -> None:
    views = list(nyc_s2_step0.vehicles)
    views[0] = VehicleView(views[0].id, views[0].zone, 450, True)
    req = nyc_s2_step0.requests[0]
    state = dataclasses.replace(
        nyc_s2_step0,
        vehicles=tuple(views),
        replan_ids=frozenset({req.id}),
        new_ids=nyc_s2_step0.new_ids - {req.id},
    )
    text = dyn_block(state)
    assert "Taxis (80: 1 busy until their arrival_time, 79 free now)" in text
    n = len(state.requests)
    assert f"({n}: {n - 1} new, 1 assigned earlier" in text


def test_parent_feedback_and_fitness(nyc_s2_step0: PlanningState) -> None:
    parent = ParentInfo(DEFAULT_OBJECTIVE_CODE, 11700.0, "the default", n_passengers=65)
    p = build_prompt(nyc_s2_step0, operator="W3", parent=parent, feedback="syntax: line 2: bad")
    assert p.blocks[-4:] == ("parent", "feedback", "W3", "format")
    assert (
        "Fitness of the parent: total passenger wait 11700 s over 65 passengers (mean 3.00 min); "
        "lower is better." in p.user
    )
    assert "syntax: line 2: bad" in p.user
    assert DEFAULT_OBJECTIVE_CODE.strip() in p.user
    blank = build_prompt(nyc_s2_step0, feedback="   ")
    assert "feedback" not in blank.blocks
    assert "feedback" not in build_prompt(nyc_s2_step0, feedback=Feedback(" ")).blocks


def test_w1_ignores_parent(nyc_s2_step0: PlanningState) -> None:
    parent = ParentInfo("def dynamic_obj_func(self):\n    pass\n", 1.0, "x")
    with_parent = build_prompt(nyc_s2_step0, operator="W1", parent=parent)
    assert with_parent.text() == build_prompt(nyc_s2_step0, operator="W1").text()


def test_bad_arguments(nyc_s2_step0: PlanningState) -> None:
    with pytest.raises(ValueError, match="parent"):
        build_prompt(nyc_s2_step0, operator="W2")
    with pytest.raises(ValueError, match="composition"):
        build_prompt(nyc_s2_step0, composition="sys+geo")
    with pytest.raises(ValueError, match="operator"):
        build_prompt(nyc_s2_step0, operator="W4")


def test_state_at_step_later_and_missing() -> None:
    sc = suite_scenario("nyc", "S2")
    st = state_at_step(sc, 1)
    assert st.step == 1 and st.time == 300
    assert st.new_ids and all(q.time >= 300 for q in st.requests if q.id in st.new_ids)
    with pytest.raises(DataError, match="no decision at step 5"):
        state_at_step(sc, 5)
    with pytest.raises(DataError, match=">= 0"):
        state_at_step(sc, -1)


def test_build_is_deterministic(nyc_s2_step0: PlanningState) -> None:
    a = build_prompt(nyc_s2_step0, composition="sys+geo+data", operator="W1")
    b = build_prompt(nyc_s2_step0, composition="sys+geo+data", operator="W1")
    assert a.messages == b.messages
