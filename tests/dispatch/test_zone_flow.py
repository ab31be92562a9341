"""Level 1's load assignment as a flow over zones has the slot assignment's optimal value."""

from __future__ import annotations

import dataclasses
from unittest.mock import patch

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import modevolve.dispatch.assignment as level1
import modevolve.dispatch.zone_flow as zone_flow_module
from modevolve.dispatch.assignment import AssignmentSettings, load_assignment, solve_assignment
from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.dispatch.zone_flow import (
    _Flow,
    manual_zone_rows,
    separable_rows,
    zone_flow,
    zone_flow_assignment,
)
from modevolve.objective_code.canonical import linear_load
from modevolve.scenarios import make_scenario
from modevolve.sim import Plan, PlanningState, simulate
from tests.dispatch.test_fleet_pruning import full_value, objective_of


def slot_optimum(cost: np.ndarray, weight: float) -> float:
    """The optimal value by the plain slot assignment over every (taxi, slot) column."""
    canon = linear_load(cost, weight)
    return value(cost, weight, load_assignment(canon))


def value(cost: np.ndarray, weight: float, taxi_of: np.ndarray) -> float:
    load = np.bincount(taxi_of, minlength=cost.shape[0])
    return float(cost[taxi_of, np.arange(taxi_of.size)].sum() + weight * (load**2).sum())


@settings(max_examples=200, deadline=None)
@given(
    st.integers(0, 2**32 - 1),
    st.integers(1, 30),
    st.sampled_from([1.0, 0.5, 3.0, 2.0**-10, 7.25]),
    st.sampled_from([2, 50, 4000]),
    st.lists(st.integers(0, 400), min_size=1, max_size=6),
)
def test_zone_slots_come_in_value_then_taxi_order(seed, taxis, weight, spread, asks) -> None:
    """Each zone's slots b[v] + w (2j + 1), generated as they are asked for, are
    the cheapest ones in (value, taxi's rank by (b, id), j) order (ties likely). An ask
    BULK_SLOTS or more past the last generates them in array passes: the same values, taxis
    and heap as generating them one by one (`heap`), so every later slot is the heap's too."""
    rng = np.random.default_rng(seed)
    pos = rng.integers(0, 3, taxis)
    b = rng.integers(0, spread, taxis).astype(float) * rng.choice([1.0, 0.25])
    flow = _Flow(np.zeros((3, 1)), b, pos, weight)
    heap = _Flow(np.zeros((3, 1)), b, pos, weight)
    for z in range(3):
        own = np.flatnonzero(pos == z)
        for k in asks:
            if not own.size:
                assert flow._slot(z, k) == np.inf
                continue
            assert flow._slot(z, k) == heap._slots_by_heap(z, k)
            assert flow.values[z] == heap.values[z] and flow.taxis[z] == heap.taxis[z]
            assert sorted(flow.heaps[z]) == sorted(heap.heaps[z])
            rank = np.argsort(np.lexsort((own, b[own])))  # each taxi's rank by (b, id)
            every = sorted(
                (b[v] + weight * (2 * j + 1), int(rank[i]), j, int(v))
                for i, v in enumerate(own)
                for j in range(k + 1)
            )
            assert flow._slot(z, k) == every[k][0]
            assert flow.values[z][: k + 1] == [e[0] for e in every[: k + 1]]
            assert flow.taxis[z][: k + 1] == [e[3] for e in every[: k + 1]]


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    zones=st.integers(1, 6),
    nv=st.integers(1, 14),
    npas=st.integers(1, 24),
    weight=st.sampled_from([0.5, 1.0, 3.0, 40.0, 100.0]),
    spread=st.sampled_from([3, 50, 2000]),
)
def test_the_zone_flow_has_the_slot_assignments_optimum(seed, zones, nv, npas, weight, spread):
    """Cold, and warm from any hint; and warm from its own answer it returns that answer; the
    flow's move costs stay those of its members."""
    rng = np.random.default_rng(seed)
    start = rng.integers(0, zones, nv)
    a = rng.integers(0, spread, (zones, npas)).astype(float)
    b = rng.integers(0, spread, nv).astype(float)
    cost = a[start] + b[:, None]
    taxi_of = zone_flow_assignment(cost, start, weight)
    assert taxi_of is not None
    assert taxi_of.shape == (npas,) and ((taxi_of >= 0) & (taxi_of < nv)).all()
    best = slot_optimum(cost, weight)
    assert value(cost, weight, taxi_of) == pytest.approx(best, abs=1e-9)
    # warm: passengers placed anywhere first (a hint wrong, partial or out of range), the
    # placement's paying cycles cancelled, previous taxis kept where they can be
    rows = separable_rows(cost, start)
    assert rows is not None
    hint = rng.integers(-1, rows[0].shape[0] + 1, npas)
    warm = zone_flow(*rows, weight, hint, rng.integers(-1, nv, npas))
    assert warm is not None and value(cost, weight, warm) == pytest.approx(best, abs=1e-9)
    again = zone_flow(*rows, weight, rows[2][warm], warm)  # the same step from its own answer
    assert again is not None and again.tolist() == warm.tolist()
    # the move costs kept up to date along each path (only the columns whose mover left, and
    # each joining member) are what `_row_anew` computes, movers too (the first of the least)
    # (FEW_MEMBERS = 0: every row that loses a member updated, not recomputed)
    nz = rows[0].shape[0]
    placed = []
    for few in (0, zone_flow_module.FEW_MEMBERS):
        with patch.object(zone_flow_module, "FEW_MEMBERS", few):
            flow = _Flow(*rows, weight)
            if not flow.warm(np.where(hint < nz, hint, -1)):
                flow = _Flow(*rows, weight)
            assert flow.place_all()
        fresh = _Flow(*rows, weight)
        fresh.zone_of[:] = flow.zone_of
        for z in range(nz):
            fresh._row_anew(z)
            assert flow.reach[z].tolist() == fresh.reach[z].tolist()
            if (flow.zone_of == z).any():
                off = np.arange(nz) != z
                assert flow.mover[z][off].tolist() == fresh.mover[z][off].tolist()
        placed.append(flow.zone_of.tolist())
    assert placed[0] == placed[1]


def test_costs_that_are_not_zone_separable_are_declined():
    start = np.array([0, 0, 1])
    cost = np.array([[1.0, 2.0], [2.0, 4.0], [0.0, 0.0]])  # taxi 1 is not taxi 0 plus a constant
    assert separable_rows(cost, start) is None
    assert zone_flow_assignment(cost, start, 10.0) is None
    assert zone_flow_assignment(cost[[0, 2]], start[[0, 2]], 0.0) is None  # no load square
    a, b, pos = separable_rows(cost[[0, 2]] + np.array([[0.0], [5.0]]), start[[0, 2]])
    assert a.tolist() == [[1.0, 2.0], [5.0, 5.0]] and b.tolist() == [0.0, 0.0]
    assert pos.tolist() == [0, 1]


def online_step(rng: np.random.Generator, nv: int, npas: int, zones: int) -> AssignmentProblem:
    """A busy online step: every passenger has asked by `time`, every taxi is free from it on."""
    tt = rng.integers(200, 900, (zones, zones))
    np.fill_diagonal(tt, 0)
    time = 36_000
    return AssignmentProblem(
        taxi_ids=np.arange(nv, dtype=np.int64),
        start=rng.integers(0, zones, nv),
        available=time + rng.integers(0, 1200, nv),
        passenger_ids=np.arange(npas, dtype=np.int64),
        origin=rng.integers(0, zones, npas),
        destination=rng.integers(0, zones, npas),
        request=time - rng.integers(0, 900, npas),
        tt=tt,
        zone_ids=tuple(range(zones)),
        time=time,
    )


#: Objective code whose weights are not multiples of 1/1024: no zone tables from its proof, but
#: its compiled costs on the kept taxis are checked zone-separable.
INEXACT = (
    "def dynamic_obj_func(self):\n"
    "    c = gb.quicksum(self.y[v, p] * (0.1 * self.distMatrix[self.taxi[v].start_pos]"
    "[self.passenger[p].origin] + self.taxi[v].arrival_time) for v in self.taxi"
    " for p in self.passenger)\n"
    "    load = gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 2"
    " for v in self.taxi)\n"
    "    self.model.setObjective(c + 300 * load, gb.GRB.MINIMIZE)\n"
)


@pytest.mark.parametrize(
    ("name", "route"),
    [
        ("default", "zone_flow"),
        ("first-job-wait", "zone_flow"),
        ("temporal-utilization", "zone_flow"),
        ("code:default", "zone_flow"),
        ("code:evolved", "zone_flow"),
        ("code:inexact", "zone_flow_assignment"),
    ],
)
def test_a_big_online_step_is_solved_by_zones_with_the_whole_fleets_value(name, route, monkeypatch):
    """The built-in objectives and proven objective code of their form are solved from the zone
    tables; other code from its compiled costs on the kept taxis, checked zone-separable. The
    step's level-1 value is the one of the slot assignment over the whole fleet (no fleet
    pruning, no zone flow)."""
    rng = np.random.default_rng(7)
    problem = online_step(rng, nv=600, npas=120, zones=8)
    inexact = name == "code:inexact"
    objective = CodeObjective.from_text(INEXACT, "x") if inexact else objective_of(name)
    calls: list[str] = []
    for what in ("zone_flow", "zone_flow_assignment"):
        real = getattr(level1, what)

        def spy(*args, real=real, what=what):  # type: ignore[no-untyped-def]
            out = real(*args)
            calls.append(what if out is not None else "declined")
            return out

        monkeypatch.setattr(level1, what, spy)
    fast = solve_assignment(problem, objective, AssignmentSettings())
    assert calls == [route]
    assert fast.info["route"] == "load-assignment"
    monkeypatch.setattr(level1, "FLEET_LIMIT", 10**12)
    whole = solve_assignment(problem, objective, AssignmentSettings())
    assert len(calls) == 1
    assert fast.objective == pytest.approx(whole.objective, rel=1e-12)
    assert full_value(problem, objective, fast.taxi_of) == pytest.approx(whole.objective, rel=1e-12)


def test_a_step_where_a_taxi_is_free_before_a_request_is_not_taken_from_the_zone_tables():
    """Paper semantics shows future requests: c3's max(., 0) can bind, so the zone tables would
    be wrong and are not used (the step is solved as before, with the same value)."""
    rng = np.random.default_rng(3)
    problem = online_step(rng, nv=600, npas=120, zones=8)
    problem = dataclasses.replace(problem, request=problem.request + 1500)
    objective = manual_objective("default")
    assert manual_zone_rows(problem, objective.weights, objective.load_weight) is None
    res = solve_assignment(problem, objective, AssignmentSettings())
    assert "zone_flow" not in res.info
    assert full_value(problem, objective, res.taxi_of) == pytest.approx(res.objective)


class _Recording:
    """A planner that gives every passenger to one taxi chosen by step, and remembers where
    that taxi stood and what the next state says of it."""

    name = "recording"

    def __init__(self) -> None:
        self.stood: dict[int, int] = {}  # passenger id -> zone id of its taxi at assignment
        self.taxi: dict[int, int] = {}  # passenger id -> that taxi's id
        self.checked = 0

    def plan(self, state: PlanningState) -> Plan:
        for pid in state.replan_ids:
            assert state.previous_zones[pid] == self.stood[pid]
            assert state.previous_taxis[pid] == self.taxi[pid]
            self.checked += 1
        assert set(state.previous_zones) == set(state.replan_ids)
        problem = AssignmentProblem.from_state(state)
        if state.replan_ids:
            assert problem.previous_zone is not None
            pairs = zip(problem.passenger_ids.tolist(), problem.previous_zone.tolist(), strict=True)
            for pid, z in pairs:
                want = state.city.index[self.stood[pid]] if pid in state.replan_ids else -1
                assert z == want
            assert problem.previous_taxi is not None
            for pid, row in zip(problem.passenger_ids.tolist(), problem.previous_taxi.tolist(),
                                strict=True):  # fmt: skip
                want = self.taxi[pid] if pid in state.replan_ids else None
                assert (int(problem.taxi_ids[row]) if row >= 0 else None) == want
        fleet = list(state.vehicles)
        taxi = fleet[state.step % len(fleet)]
        route = tuple(q.id for q in state.requests)
        self.stood.update((pid, taxi.zone) for pid in route)
        self.taxi.update((pid, taxi.id) for pid in route)
        return Plan({taxi.id: route} if route else {})


def test_each_replanned_passenger_comes_with_its_taxis_zone_at_the_last_decision():
    planner = _Recording()
    simulate(make_scenario("nyc", 60, 5, 900, seed=4), planner, "online")
    assert planner.checked > 20
