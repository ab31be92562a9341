"""The simulator jumps over idle decision steps: the same run as stepping through every one."""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from tests.sim.test_engine import RandomPlanner

from modevolve.cities import City
from modevolve.dispatch import GreedyDispatcher
from modevolve.scenarios import MAX_HORIZON_S, Request, Scenario, Vehicle
from modevolve.sim import (
    TIMING_KEYS,
    Plan,
    PlanningState,
    SimResult,
    SimSettings,
    n_decisions,
    simulate,
    watching,
)


@st.composite
def sparse_scenarios(draw: Any) -> Scenario:
    """Small cities and requests in bursts far apart (long idle stretches between them)."""
    n = draw(st.integers(2, 4))
    tt = np.array(
        [[0 if i == j else draw(st.integers(1, 900)) for j in range(n)] for i in range(n)],
        dtype=float,
    )
    city = City("rand", tuple(range(1, n + 1)), tuple("abcd"[:n]), tt, np.ones((n, n)))
    bursts = draw(st.lists(st.integers(0, 20_000), min_size=1, max_size=4))
    times = [b + draw(st.integers(0, 700)) for b in bursts for _ in range(draw(st.integers(1, 4)))]
    reqs = tuple(
        Request(i, draw(st.integers(1, n)), draw(st.integers(1, n)), t) for i, t in enumerate(times)
    )
    vehs = tuple(
        Vehicle(i, draw(st.integers(1, n)), draw(st.integers(0, 3000)))
        for i in range(draw(st.integers(1, 3)))
    )
    horizon = max(times) + 1 + draw(st.sampled_from([0, 299, 3600, 30_000]))
    return Scenario(city, reqs, vehs, horizon)


class Recording(RandomPlanner):
    """Random routes, and every state it was handed (its step, time and batch)."""

    name = "recording"

    def __init__(self, seed: int) -> None:
        super().__init__(seed)
        self.seen: list[tuple[int, int, int, tuple[int, ...], tuple[Any, ...]]] = []

    def plan(self, state: PlanningState) -> Plan:
        ids = tuple(q.id for q in state.requests)
        self.seen.append((state.step, state.n_steps, state.time, ids, state.vehicles))
        return super().plan(state)


def _same(a: SimResult, b: SimResult) -> None:
    timing = TIMING_KEYS
    assert a.records == b.records
    assert a.events == b.events
    strip = [{k: v for k, v in s.items() if k not in timing} for s in (*a.steps, *b.steps)]
    assert strip[: len(a.steps)] == strip[len(a.steps) :]
    assert {k: v for k, v in a.metrics.items() if k not in timing} == {
        k: v for k, v in b.metrics.items() if k not in timing
    }


@settings(max_examples=80, deadline=None)
@given(
    sparse_scenarios(),
    st.sampled_from(["paper", "online"]),
    st.sampled_from([None, 60, 300, 450]),
    st.integers(0, 1000),
)
def test_skipping_idle_steps_changes_nothing(
    sc: Scenario, semantics: str, interval: int | None, seed: int
) -> None:
    skipped, stepped = Recording(seed), Recording(seed)
    a = simulate(sc, skipped, semantics, interval)
    b = simulate(sc, stepped, semantics, interval, skip_idle=False)
    _same(a, b)
    assert skipped.seen == stepped.seen  # same steps, same numbering, same states
    greedy = simulate(sc, GreedyDispatcher(), semantics, interval)
    _same(greedy, simulate(sc, GreedyDispatcher(), semantics, interval, skip_idle=False))
    assert greedy.metrics["n_served"] == len(sc.requests)


@given(
    st.integers(1, 50_000),
    st.lists(st.integers(0, MAX_HORIZON_S - 1), max_size=5),
    st.sampled_from(["paper", "online"]),
    st.sampled_from([None, 1, 7, 30, 300, 301]),
)
def test_n_decisions_is_the_stepping_count(
    horizon: int, times: list[int], semantics: str, interval: int | None
) -> None:
    """The closed form equals the release's loop: extend until the last request is visible."""
    city = City("one", (1,), ("a",), np.zeros((1, 1)), np.ones((1, 1)))
    horizon = max([horizon, *(t + 1 for t in times)])
    reqs = tuple(Request(i, 1, 1, t) for i, t in enumerate(times))
    sc = Scenario(city, reqs, (Vehicle(0, 1, 0),), horizon)
    s = SimSettings(semantics, interval)
    n = math.ceil(horizon / s.step_s)
    last = max(times, default=-1)
    while (n - 1) * s.step_s + s.lookahead_s <= last:
        n += 1
    assert n_decisions(sc, s) == n


def test_a_request_in_the_far_future_takes_no_time(tiny: City) -> None:
    """5 passengers, one at the end of the one-week limit: the idle steps before it are jumped
    (a watcher sees only the few steps where something happens), not simulated one by one."""
    late = MAX_HORIZON_S - 1
    reqs = (*(Request(i, 1, 2, 60 * i) for i in range(4)), Request(4, 2, 3, late))
    sc = Scenario(tiny, reqs, (Vehicle(0, 1, 0), Vehicle(1, 3, 0)), MAX_HORIZON_S)
    for semantics in ("paper", "online"):
        seen = _Counter()
        t0 = time.perf_counter()
        with watching(seen):
            res = simulate(sc, GreedyDispatcher(), semantics)
        assert time.perf_counter() - t0 < 5
        step = SimSettings(semantics).step_s
        assert seen.n_steps == n_decisions(sc, SimSettings(semantics)) > 2000
        assert len(seen.steps) < 20  # of thousands of decision steps
        far = res.records[4]
        assert far.served and far.assigned == (late // step) * step + (
            step if semantics == "online" and late % step else 0
        )
        assert res.steps[-1]["step"] == far.assigned // step


class _Counter:
    """A `StepWatcher` that records the steps a run begins."""

    def __init__(self) -> None:
        self.n_steps = 0
        self.steps: list[int] = []

    def start(self, n_steps: int, step_s: int) -> None:
        self.n_steps = n_steps

    def step(self, step: int, time_s: int) -> None:
        self.steps.append(step)
