"""The simulator against hand-computed runs, and its invariants on random scenarios."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modevolve.cities import City
from modevolve.dispatch import GreedyDispatcher
from modevolve.errors import PlanError
from modevolve.scenarios import Request, Scenario, Vehicle
from modevolve.sim import Plan, PlanningState, check_invariants, decision_times, simulate
from modevolve.sim.engine import SimSettings


def two_taxi(city: City) -> Scenario:
    """Taxi 0 at zone 1, taxi 1 at zone 3; three requests (see test docstrings for the plan)."""
    reqs = (Request(0, 2, 3, 50), Request(1, 1, 2, 400), Request(2, 3, 1, 10))
    return Scenario(city, reqs, (Vehicle(0, 1, 0), Vehicle(1, 3, 0)), 600)


def _by_id(result):
    return {r.id: r for r in result.records}


def test_two_taxis_paper_semantics(tiny) -> None:
    """Step 0 sees requests 2 (t=10) and 0 (t=50) ahead of time; greedy: 2 -> taxi 1 (already
    there: pickup 10, drop 210 at zone 1), 0 -> taxi 0 (arrives 100, wait 50, drop 260).
    Step 1 (t=300) sees request 1 (t=400): taxi 1 at zone 1 arrives at 300, waits, pickup 400."""
    res = simulate(two_taxi(tiny), GreedyDispatcher(), semantics="paper")
    r = _by_id(res)
    assert (r[2].vehicle, r[2].pickup_arrival, r[2].pickup, r[2].dropoff) == (1, 0, 10, 210)
    assert (r[0].vehicle, r[0].pickup_arrival, r[0].pickup, r[0].dropoff) == (0, 100, 100, 260)
    assert (r[1].vehicle, r[1].pickup_arrival, r[1].pickup, r[1].dropoff) == (1, 300, 400, 500)
    assert [r[i].wait for i in range(3)] == [50, 0, 0]
    assert res.metrics["mean_wait_s"] == pytest.approx(50 / 3)
    assert res.metrics["completion_time_s"] == 500
    assert res.metrics["n_decisions"] == 2
    assert check_invariants(res) == []


def test_two_taxis_online_semantics(tiny) -> None:
    """Decisions every 100 s, requests known from their time: at t=100 requests 2 and 0 are
    known; 2 -> taxi 1 (pickup 100, wait 90, drop 300), 0 -> taxi 0 (arrives 200, wait 150,
    drop 360); at t=400 request 1 -> taxi 1 (at zone 1, pickup 400, wait 0)."""
    res = simulate(two_taxi(tiny), GreedyDispatcher(), semantics="online", interval=100)
    r = _by_id(res)
    assert (r[2].vehicle, r[2].pickup, r[2].dropoff, r[2].wait) == (1, 100, 300, 90)
    assert (r[0].vehicle, r[0].pickup, r[0].dropoff, r[0].wait) == (0, 200, 360, 150)
    assert (r[1].vehicle, r[1].pickup, r[1].dropoff, r[1].wait) == (1, 400, 500, 0)
    assert res.metrics["mean_wait_s"] == pytest.approx(80.0)
    assert [e.time for e in res.events if e.kind == "assigned"] == [100, 100, 400]


class Scripted:
    """A planner that returns fixed routes per step (for re-planning tests)."""

    name = "scripted"

    def __init__(self, per_step):
        self.per_step = per_step
        self.seen: list[PlanningState] = []

    def plan(self, state: PlanningState) -> Plan:
        self.seen.append(state)
        return Plan(self.per_step[len(self.seen) - 1])


def test_queued_tasks_are_replanned_and_heads_are_not(tiny) -> None:
    """Step 0 queues requests 2 then 0 on taxi 1. At t=300 the head (2: drop 210) is done and 0
    is in execution (it became head at 210), so nothing is re-planned; request 1 is new."""
    sc = Scenario(
        tiny,
        (Request(0, 2, 3, 50), Request(1, 1, 2, 400), Request(2, 3, 1, 10), Request(3, 1, 3, 20)),
        (Vehicle(0, 1, 0), Vehicle(1, 3, 0)),
        600,
    )
    planner = Scripted([{1: (2, 0, 3)}, {0: (1, 3)}])
    res = simulate(sc, planner)
    s1 = planner.seen[1]
    # taxi 1: 2 picked at 10, drop 210 at zone 1; 0 head from 210: arrive 310 > 300 -> executing;
    # 3 was queued behind it -> re-planned at step 1 together with the new request 1.
    assert s1.replan_ids == {3}
    assert s1.new_ids == {1}
    v1 = next(v for v in s1.vehicles if v.id == 1)
    assert v1.busy and v1.zone == 3 and v1.available == 310 + 160
    r = _by_id(res)
    assert r[3].vehicle == 0 and r[1].vehicle == 0
    assert check_invariants(res) == []


def test_plan_must_cover_batch(tiny) -> None:
    with pytest.raises(PlanError, match="unassigned"):
        simulate(two_taxi(tiny), Scripted([{0: (2,)}]))
    with pytest.raises(PlanError, match="assigned twice"):
        simulate(two_taxi(tiny), Scripted([{0: (2, 0), 1: (2,)}]))
    with pytest.raises(PlanError, match="unknown taxi"):
        simulate(two_taxi(tiny), Scripted([{7: (2, 0)}]))
    # as many ids as asked, but not the ones asked: the array check sends them to the walk
    with pytest.raises(PlanError, match="passenger 2 assigned twice"):
        simulate(two_taxi(tiny), Scripted([{0: (2,), 1: (2,)}]))
    for odd in (2.5, "0", True):
        with pytest.raises(PlanError, match="not in this batch"):
            simulate(two_taxi(tiny), Scripted([{0: (2, odd)}]))
    with pytest.raises(PlanError, match="not integers"):  # a taxi id 0.0 equals taxi 0's
        simulate(two_taxi(tiny), Scripted([{0.0: (2, 0)}]))


def test_zero_length_trip_completes(tiny) -> None:
    sc = Scenario(tiny, (Request(0, 2, 2, 30),), (Vehicle(0, 1, 0),), 300)
    res = simulate(sc, GreedyDispatcher())
    r = res.records[0]
    assert (r.pickup_arrival, r.pickup, r.dropoff) == (100, 100, 100)


def test_decision_times_cover_every_request(tiny) -> None:
    sc = Scenario(tiny, (Request(0, 1, 2, 599),), (Vehicle(0, 1, 0),), 600)
    assert decision_times(sc, SimSettings("paper")) == [0, 300]
    assert decision_times(sc, SimSettings("online", 30))[-1] == 600


@st.composite
def scenarios(draw):
    n = draw(st.integers(2, 5))
    tt = np.array(
        [[0 if i == j else draw(st.integers(1, 400)) for j in range(n)] for i in range(n)],
        dtype=float,
    )
    city = City("rand", tuple(range(1, n + 1)), tuple("abcde"[:n]), tt, np.ones((n, n)))
    horizon = draw(st.sampled_from([300, 600, 900]))
    p = draw(st.integers(0, 12))
    reqs = tuple(
        Request(
            i,
            draw(st.integers(1, n)),
            draw(st.integers(1, n)),
            draw(st.integers(0, horizon - 1)),
        )
        for i in range(p)
    )
    c = draw(st.integers(1, 4))
    vehs = tuple(Vehicle(i, draw(st.integers(1, n)), draw(st.integers(0, 200))) for i in range(c))
    return Scenario(city, reqs, vehs, horizon)


class RandomPlanner:
    """Random assignment and order: exercises arbitrary queues and re-planning."""

    name = "random"

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def plan(self, state: PlanningState) -> Plan:
        ids = [q.id for q in state.requests]
        self.rng.shuffle(ids)
        routes: dict[int, list[int]] = {}
        for pid in ids:
            v = state.vehicles[int(self.rng.integers(len(state.vehicles)))].id
            routes.setdefault(v, []).append(pid)
        return Plan({v: tuple(r) for v, r in routes.items()})


@settings(max_examples=60, deadline=None)
@given(scenarios(), st.sampled_from(["paper", "online"]), st.integers(0, 1000))
def test_invariants_hold_for_any_planner(sc, semantics, seed) -> None:
    for planner in (GreedyDispatcher(), RandomPlanner(seed)):
        res = simulate(sc, planner, semantics=semantics)
        assert check_invariants(res) == []
        assert res.metrics["n_served"] == len(sc.requests)
        assert all(r.wait >= 0 for r in res.records)
        served = sorted(e.passenger for e in res.events if e.kind == "dropped_off")
        assert served == sorted(q.id for q in sc.requests)


def test_same_run_twice_is_identical(nyc) -> None:
    from modevolve.scenarios import suite_scenario

    sc = suite_scenario(nyc, "S4")
    a = simulate(sc, GreedyDispatcher(), semantics="online")
    b = simulate(sc, GreedyDispatcher(), semantics="online")
    assert a.records == b.records and a.events == b.events


class CheckingPlanner(RandomPlanner):
    """A random planner that checks what the simulator hands over: the request arrays are the
    requests' own numbers, the warm start is its own last plan (each replanned passenger's
    taxi and that taxi's zone then), and level 1's step is the same read from the arrays or
    from the objects."""

    name = "checking"

    def __init__(self, seed: int) -> None:
        super().__init__(seed)
        self.last: dict[int, tuple[int, int]] = {}  # passenger -> (taxi id, its zone id)
        self.steps = 0

    def plan(self, state: PlanningState) -> Plan:
        import dataclasses

        from modevolve.dispatch.problem import AssignmentProblem

        given = state.arrays()
        assert given is not None
        idx = state.city.index
        qs = state.requests
        assert given.ids.tolist() == [q.id for q in qs]
        assert given.origin.tolist() == [idx[q.origin] for q in qs]
        assert given.destination.tolist() == [idx[q.destination] for q in qs]
        assert given.time.tolist() == [q.time for q in qs]
        assert dict(state.previous_taxis) == {p: self.last[p][0] for p in state.replan_ids}
        assert dict(state.previous_zones) == {p: self.last[p][1] for p in state.replan_ids}
        assert set(state.previous_zones) == set(state.replan_ids)
        a = AssignmentProblem.from_state(state)
        b = AssignmentProblem.from_state(dataclasses.replace(state, request_arrays=None))
        for f in dataclasses.fields(a):
            x, y = getattr(a, f.name), getattr(b, f.name)
            assert (x is None and y is None) or np.array_equal(np.asarray(x), np.asarray(y))
        # arrays that name another tuple are not read
        assert dataclasses.replace(state, requests=tuple(list(qs))).arrays() is None
        plan = super().plan(state)
        zone = {v.id: v.zone for v in state.vehicles}
        for vid, route in plan.routes.items():
            for pid in route:
                self.last[pid] = (vid, zone[vid])
        self.steps += 1
        return plan


@settings(max_examples=40, deadline=None)
@given(scenarios(), st.sampled_from(["paper", "online"]), st.integers(0, 1000))
def test_the_request_arrays_are_the_requests(sc, semantics, seed) -> None:
    planner = CheckingPlanner(seed)
    res = simulate(sc, planner, semantics=semantics, interval=60 if semantics == "online" else None)
    assert check_invariants(res) == []
    assert planner.steps > 0 or not sc.requests
