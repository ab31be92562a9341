"""Repositioning in the one loop: hand-computed moves, the checks on a plan's moves, and the
invariants on random scenarios with the rebalancing policies on."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modevolve.cities import City
from modevolve.dispatch import GreedyDispatcher
from modevolve.errors import PlanError
from modevolve.reposition import Rebalancing, RepositioningPlanner, forecast_for
from modevolve.scenarios import Request, Scenario, Vehicle
from modevolve.sim import Plan, PlanningState, check_invariants, simulate


class Scripted:
    """Moves and routes given per decision time; called at every step."""

    name = "scripted"
    plans_every_step = True

    def __init__(self, moves: dict[int, dict[int, int]], routes: dict[int, dict]) -> None:
        self.moves, self.routes, self.seen = moves, routes, []

    def plan(self, state: PlanningState) -> Plan:
        self.seen.append(state)
        routes = self.routes.get(state.time, {})
        return Plan(routes, moves=self.moves.get(state.time, {}))


def test_a_move_takes_its_travel_time_and_an_en_route_taxi_drives_on(tiny) -> None:
    """Taxi 0 at zone 1 is sent to zone 2 at t=0 (arrives at 100). Request 0 (zone 3, t=40) is
    assigned at t=50 while it drives: it is seen at zone 2, available at 100, and reaches zone 3
    at 100 + TR[2][3] = 260."""
    sc = Scenario(tiny, (Request(0, 3, 1, 40),), (Vehicle(0, 1, 0),), 300)
    planner = Scripted({0: {0: 2}}, {50: {0: (0,)}})
    res = simulate(sc, planner, semantics="online", interval=50)
    view = next(s for s in planner.seen if s.time == 50).vehicles[0]
    assert (view.zone, view.available, view.busy, view.repositioning) == (2, 100, False, True)
    assert not view.idle_at(50)
    rec = res.records[0]
    assert (rec.pickup_arrival, rec.pickup, rec.wait) == (260, 260, 220)
    assert [(m.origin, m.destination, m.depart, m.arrive) for m in res.moves] == [(1, 2, 0, 100)]
    assert res.metrics["reposition_moves"] == 1
    assert res.metrics["reposition_s"] == 100
    assert res.metrics["vehicle_empty_s"] == 100 + 160
    assert res.metrics["empty_per_served_s"] == 260
    assert check_invariants(res) == []


def test_the_checker_catches_a_teleporting_move(tiny) -> None:
    sc = Scenario(tiny, (Request(0, 3, 1, 40),), (Vehicle(0, 1, 0),), 300)
    res = simulate(sc, Scripted({0: {0: 2}}, {50: {0: (0,)}}), semantics="online", interval=50)
    fast = replace(res, moves=(replace(res.moves[0], arrive=60),))
    assert any("takes 60s, travel time 100s" in p for p in check_invariants(fast))
    wrong = replace(res, moves=(replace(res.moves[0], origin=3),))
    assert any("leaves zone 3" in p for p in check_invariants(wrong))


@pytest.mark.parametrize(
    ("moves", "routes", "needle"),
    [
        ({0: {0: 1}}, {}, "to its own zone"),
        ({0: {0: 9}}, {}, "unknown zone 9"),
        ({0: {5: 2}}, {}, "unknown taxi 5"),
        ({0: {0: 2}, 50: {0: 3}}, {}, "not idle"),  # still driving
        ({50: {0: 2}}, {50: {0: (0,)}}, "not idle"),  # routed in the same plan
    ],
)
def test_only_idle_taxis_move(tiny, moves, routes, needle) -> None:
    late = not routes  # no request to plan before the moves are checked
    sc = Scenario(tiny, (Request(0, 3, 1, 290 if late else 40),), (Vehicle(0, 1, 0),), 300)
    with pytest.raises(PlanError, match=needle):
        simulate(sc, Scripted(moves, routes), semantics="online", interval=50)


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    n = draw(st.integers(2, 5))
    tt = np.array(
        [[0 if i == j else draw(st.integers(1, 400)) for j in range(n)] for i in range(n)],
        dtype=float,
    )
    od = np.array([[draw(st.integers(0, 5)) for _ in range(n)] for _ in range(n)], dtype=float)
    od[0, 0] += 1.0
    city = City("rand", tuple(range(1, n + 1)), tuple("abcde"[:n]), tt, od)
    horizon = draw(st.sampled_from([300, 600, 900]))
    reqs = tuple(
        Request(
            i, draw(st.integers(1, n)), draw(st.integers(1, n)), draw(st.integers(0, horizon - 1))
        )
        for i in range(draw(st.integers(0, 14)))
    )
    c = draw(st.integers(1, 6))
    vehs = tuple(Vehicle(i, draw(st.integers(1, n)), draw(st.integers(0, 200))) for i in range(c))
    return Scenario(city, reqs, vehs, horizon)


class RandomPlanner:
    """Random assignment and order, to any taxi (en route ones included)."""

    name = "random"

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def plan(self, state: PlanningState) -> Plan:
        routes: dict[int, list[int]] = {}
        for q in state.requests:
            v = state.vehicles[int(self.rng.integers(len(state.vehicles)))].id
            routes.setdefault(v, []).append(q.id)
        return Plan({v: tuple(r) for v, r in routes.items()})


@settings(max_examples=60, deadline=None)
@given(
    scenarios(),
    st.sampled_from(["paper", "online"]),
    st.booleans(),
    st.integers(60, 1200),
    st.sampled_from([0.0, 0.3, 0.7]),
    st.integers(0, 1000),
)
def test_invariants_hold_with_repositioning(sc, semantics, lookahead, window, threshold, seed):
    """Every passenger served exactly once, waits non-negative, and every move starts where its
    taxi is, once free, and takes its travel time (the checker's timeline)."""
    policy = Rebalancing("test", lookahead, window, threshold)
    for inner in (GreedyDispatcher(), RandomPlanner(seed)):
        res = simulate(sc, RepositioningPlanner(inner, policy, forecast_for(sc)), semantics)
        assert check_invariants(res) == []
        assert res.metrics["n_served"] == len(sc.requests)
        assert all(r.wait >= 0 for r in res.records)
        served = sorted(e.passenger for e in res.events if e.kind == "dropped_off")
        assert served == sorted(q.id for q in sc.requests)
        for m in res.moves:
            assert m.arrive - m.depart == sc.city.travel_seconds(m.origin, m.destination) > 0
        assert res.metrics["reposition_moves"] == len(res.moves)
