"""Batch insertion with re-optimisation: complete, feasible plans never worse than appending."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modevolve.baselines.insertion import InsertionPlanner, InsertionSettings, RouteSet
from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.scenarios import Request, Scenario, Vehicle
from modevolve.sim import Plan, PlanningState, VehicleView, check_invariants, simulate

from .helpers import small_scenarios, three_zone_city

CITY = three_zone_city()


@st.composite
def states(draw) -> PlanningState:
    """A decision step at t=300 with busy and idle taxis and a batch (new and re-planned)."""
    z = CITY.zone_ids
    n_c = draw(st.integers(1, 4))
    vehicles = tuple(
        VehicleView(i, draw(st.sampled_from(z)), 300 + draw(st.integers(0, 600)), busy)
        for i, busy in enumerate(draw(st.lists(st.booleans(), min_size=n_c, max_size=n_c)))
    )
    n_p = draw(st.integers(0, 9))
    reqs = tuple(
        Request(
            10 + i, draw(st.sampled_from(z)), draw(st.sampled_from(z)), draw(st.integers(0, 599))
        )
        for i in range(n_p)
    )
    replan = frozenset(q.id for q in reqs if q.time < 300)
    return PlanningState(
        300,
        1,
        3,
        CITY,
        vehicles,
        reqs,
        frozenset(q.id for q in reqs) - replan,
        replan,
        "paper",
        900,
    )


def planned_waits(state: PlanningState, plan: Plan) -> list[int]:
    """Per-passenger planned waits of `plan`, scheduled from the vehicle views."""
    p = AssignmentProblem.from_state(state)
    rs = RouteSet(p)
    col = {int(pid): j for j, pid in enumerate(p.passenger_ids)}
    row = {int(vid): v for v, vid in enumerate(p.taxi_ids)}
    out = []
    for vid, route in plan.routes.items():
        t, z = rs.t0[row[vid]], rs.start[row[vid]]
        for pid in route:
            j = col[pid]
            pick = max(t + rs.tt[z][rs.o[j]], rs.r[j])
            out.append(pick - rs.r[j])
            t, z = pick + rs.serve[j], rs.d[j]
    return out


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(states())
def test_plan_is_complete_feasible_and_no_worse_than_appending(state: PlanningState) -> None:
    plan = InsertionPlanner().plan(state)
    served = [pid for route in plan.routes.values() for pid in route]
    assert sorted(served) == sorted(q.id for q in state.requests)
    assert set(plan.routes) <= {v.id for v in state.vehicles}
    waits = planned_waits(state, plan)
    assert min(waits, default=0) >= 0
    assert sum(waits) == plan.stats["planned_wait_s"]
    greedy = sum(planned_waits(state, GreedyDispatcher().plan(state)))
    append_only = InsertionPlanner(InsertionSettings(max_passes=0))
    assert sum(waits) <= greedy
    assert sum(waits) <= sum(planned_waits(state, append_only.plan(state)))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(small_scenarios(CITY))
def test_simulated_runs_pass_invariants(scenario: Scenario) -> None:
    res = simulate(scenario, InsertionPlanner())
    assert check_invariants(res) == []
    again = simulate(scenario, InsertionPlanner())
    assert again.total_wait_s == res.total_wait_s


def test_inserts_in_front_when_cheaper() -> None:
    """One taxi at zone 1. A (zone 3 -> 1, t=100) first: pickup 200 (wait 100), drop 400, then B
    (zone 1 -> 2, t=110) at 400 (wait 290): 390. B first: pickup 110, drop 210, reach zone 3 at
    370 (A waits 270): 270. Insertion puts B (inserted second) in front of A."""
    reqs = (Request(0, 3, 1, 100), Request(1, 1, 2, 110))
    sc = Scenario(CITY, reqs, (Vehicle(0, 1, 0),), 900)
    view = (VehicleView(0, 1, 0, False),)
    ids = frozenset({0, 1})
    state = PlanningState(0, 0, 1, CITY, view, reqs, ids, frozenset(), "paper", 900)
    plan = InsertionPlanner().plan(state)
    assert plan.routes == {0: (1, 0)}
    assert plan.stats["planned_wait_s"] == 270
    res = simulate(sc, InsertionPlanner(), interval=900)  # one decision sees both
    assert check_invariants(res) == [] and res.total_wait_s == 270
