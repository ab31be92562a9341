"""City-day speed-ups that must not move a number: the linear route's tie spreading, one-passenger
sequencing, level-2 jobs and the simulator's `Fleet` equal what they replace."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modevolve.dispatch.assignment import spread_argmin
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.sequencing import (
    ENUMERATION_LIMIT,
    sequence,
    sequence_local_search,
    sequence_many,
)
from modevolve.dispatch.two_level import (
    Level2Memo,
    SequencingSettings,
    level2_jobs,
    level2_plan,
    level2_routes,
)
from modevolve.scenarios import make_scenario
from modevolve.sim import Plan, PlanningState, VehicleView, simulate
from modevolve.sim.state import Fleet


def spread_argmin_loop(cost: np.ndarray) -> np.ndarray:
    """The linear route's rule as first written: passengers in order, each to the least-loaded
    of its cheapest taxis, then the smallest index."""
    best = cost.min(axis=0)
    load = np.zeros(cost.shape[0], dtype=np.int64)
    out = np.empty(cost.shape[1], dtype=np.int64)
    for p in range(cost.shape[1]):
        tied = np.flatnonzero(cost[:, p] <= best[p] + 1e-9)
        v = int(tied[np.argmin(load[tied])])
        out[p] = v
        load[v] += 1
    return out


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 40), st.integers(0, 60), st.integers(1, 6))
def test_spread_argmin_is_the_loop(seed, nv, npas, levels) -> None:
    """Few distinct costs (many ties): the same taxi for every passenger."""
    cost = np.random.default_rng(seed).integers(0, levels, size=(nv, npas)).astype(float)
    assert spread_argmin(cost).tolist() == spread_argmin_loop(cost).tolist()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6))
def test_one_passenger_sequence_is_the_general_one(seed) -> None:
    rng = np.random.default_rng(seed)
    tt = rng.integers(0, 900, size=(6, 6))
    s, o, d = (int(x) for x in rng.integers(0, 6, 3))
    t0, r = (int(x) for x in rng.integers(0, 2000, 2))
    fast = sequence(s, t0, [o], [d], [r], tt)
    general = sequence_local_search(s, t0, [o], [d], [r], tt)  # through the instance
    assert (fast.order, fast.pickup_arrival, fast.pickup, fast.dropoff, fast.total_wait) == (
        general.order, general.pickup_arrival, general.pickup, general.dropoff, general.total_wait
    )  # fmt: skip
    assert fast.method == "exact" and fast.pickup_arrival == (t0 + int(tt[s, o]),)


def test_one_passenger_sequence_refuses_as_before() -> None:
    with pytest.raises(ValueError, match="out of range"):
        sequence(0, 0, [7], [1], [0], np.zeros((3, 3), dtype=np.int64))


def test_level2_jobs_group_each_taxis_columns_in_order() -> None:
    rng = np.random.default_rng(4)
    tt = rng.integers(1, 500, size=(5, 5))
    problem = AssignmentProblem(
        taxi_ids=np.arange(8) + 30, start=rng.integers(0, 5, 8), available=rng.integers(0, 99, 8),
        passenger_ids=np.arange(20), origin=rng.integers(0, 5, 20),
        destination=rng.integers(0, 5, 20), request=rng.integers(0, 99, 20), tt=tt,
        zone_ids=tuple(range(5)),
    )  # fmt: skip
    taxi_of = rng.integers(0, 8, 20)
    jobs, taxis = level2_jobs(problem, taxi_of)
    for v, (job, (vid, cols)) in zip(
        np.unique(taxi_of), zip(jobs, taxis, strict=True), strict=True
    ):
        assert vid == 30 + v and cols.tolist() == np.flatnonzero(taxi_of == v).tolist()
        assert (job.start, job.t0) == (int(problem.start[v]), int(problem.available[v]))
        assert job.origins == tuple(problem.origin[cols].tolist())
    assert level2_jobs(problem, np.zeros(0, dtype=np.int64)) == ([], [])


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6), st.integers(1, 12), st.integers(0, 30), st.sampled_from([12, 3, 0]))
def test_level2_plan_is_every_taxi_sequenced(seed, nv, npas, exact_limit) -> None:
    """Taxis of up to ENUMERATION_LIMIT passengers sequenced together: the same routes (in taxi
    order), planned wait and longest route as sequencing every taxi's job, whatever the exact
    limit; the memo holds only the jobs sequenced one by one."""
    rng = np.random.default_rng(seed)
    tt = rng.integers(0, 500, size=(5, 5))
    problem = AssignmentProblem(
        taxi_ids=rng.permutation(nv) + 30, start=rng.integers(0, 5, nv),
        available=rng.integers(0, 900, nv), passenger_ids=rng.permutation(npas) + 7,
        origin=rng.integers(0, 5, npas), destination=rng.integers(0, 5, npas),
        request=rng.integers(0, 900, npas), tt=tt, zone_ids=tuple(range(5)),
    )  # fmt: skip
    taxi_of = rng.integers(0, nv, npas)
    jobs, taxis = level2_jobs(problem, taxi_of)
    seqs = sequence_many(jobs, tt, exact_limit=exact_limit)
    routes = level2_routes(problem, taxis, seqs)
    chosen = SequencingSettings(exact_limit=exact_limit)
    got = level2_plan(problem, taxi_of, chosen)
    assert list(got[0].items()) == list(routes.items())
    assert got[1] == sum(q.total_wait for q in seqs)
    assert got[2] == max((len(q.order) for q in seqs), default=0)
    memo = Level2Memo()
    again = replace(problem, available=problem.available + (problem.taxi_ids % 2) * 60)
    for step in (problem, problem, again, problem):
        want = level2_plan(step, taxi_of, chosen)
        assert level2_plan(step, taxi_of, chosen, memo) == want
    upto = max(1, min(exact_limit, ENUMERATION_LIMIT))
    assert {len(job.origins) for job in memo.results} == {
        len(job.origins) for job in jobs if len(job.origins) > upto
    }
    assert memo.known(tt.copy()) == {}  # other travel times: nothing known


def test_fleet_is_a_sequence_of_views() -> None:
    fleet = Fleet(
        np.array([5, 2, 9]), np.array([1, 0, 1]), np.array([30, 0, 70]),
        np.array([True, False, True]), (11, 12),
    )  # fmt: skip
    views = (
        VehicleView(5, 12, 30, True),
        VehicleView(2, 11, 0, False),
        VehicleView(9, 12, 70, True),
    )
    assert len(fleet) == 3 and tuple(fleet) == views
    assert fleet[-1] == views[-1] and tuple(fleet[1:]) == views[1:]
    assert sorted(fleet, key=lambda v: v.id)[0] == views[1]
    assert fleet == views and fleet == replace(fleet, ids=fleet.ids.copy())


class _Checking:
    """A planner that checks each step's problem from the `Fleet` against the one from views."""

    name = "checking"

    def __init__(self) -> None:
        self.steps = 0

    def plan(self, state: PlanningState) -> Plan:
        assert isinstance(state.vehicles, Fleet)
        fast = AssignmentProblem.from_state(state)
        slow = AssignmentProblem.from_state(
            PlanningState(**{**state.__dict__, "vehicles": tuple(state.vehicles)})
        )
        for key in ("taxi_ids", "start", "available", "passenger_ids", "origin", "request"):
            assert getattr(fast, key).tolist() == getattr(slow, key).tolist(), key
        self.steps += 1
        taxi = int(fast.taxi_ids[self.steps % fast.n_taxis])
        return Plan({taxi: tuple(int(p) for p in fast.passenger_ids)})


def test_the_fleet_problem_is_the_views_problem() -> None:
    planner = _Checking()
    simulate(make_scenario("nyc", 40, 7, 900, seed=2), planner, "online")
    assert planner.steps > 5
