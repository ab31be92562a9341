"""Priority functions: extraction, checking (hostile code refused, nothing run), the matcher."""

from __future__ import annotations

import ast
import builtins

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from llm_search_programs import FIRST_JOB_WAIT, LATENESS, fenced, three_zone_city

from modevolve.baselines.llm_search.priority import (
    PRIORITY_ENTRY,
    SEED_CODE,
    MatchSettings,
    PriorityPlanner,
    check_priority,
    extract_thought,
    match,
    parse_priority,
    parse_priority_code,
)
from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.objective_code import ObjectiveCodeError, check_code, probe_context
from modevolve.scenarios import Request, Scenario, Vehicle
from modevolve.sim import check_invariants, simulate
from modevolve.sim.state import Plan, PlanningState

# -------------------------------------------------------------------------------------------------
# extraction and checking


def test_eoh_answer_gives_thought_and_code() -> None:
    text = "<think>try {not this}</think>\n" + fenced(LATENESS, "Serve the earliest reachable")
    prog = parse_priority(text)
    assert prog.thought == "Serve the earliest reachable"
    assert prog.function_name == "priority"
    assert prog.score(probe_context(), 10, 50) == pytest.approx(0 + 0 - 5)


def test_bare_def_and_versioned_name_are_accepted() -> None:
    prog = parse_priority("Here it is:\n" + LATENESS.replace("priority", "priority_v2"))
    assert prog.function_name == "priority_v2"
    assert prog.thought == ""


def test_parameters_may_have_other_names() -> None:
    code = "def priority(self, taxi_id, pid):\n    return self.taxi[taxi_id].arrival_time\n"
    assert parse_priority_code(code).score(probe_context(), 11, 50) == 40


def test_thought_ignores_braces_in_code() -> None:
    code = "def priority(self, v, p):\n    d = {1: 2}\n    return d[1]\n"
    assert extract_thought(fenced(code), code) == ""
    assert extract_thought("{a {nested} idea}\n" + fenced(code), code) == "a {nested} idea"


def test_objective_checker_unchanged_for_objectives() -> None:
    """The objective entry point still refuses a priority function (and vice versa)."""
    with pytest.raises(ObjectiveCodeError, match="dynamic_obj_func"):
        check_code(LATENESS)
    objective = (
        "def dynamic_obj_func(self):\n"
        "    self.model.setObjective(gb.quicksum(self.y[v, p] for v in self.taxi "
        "for p in self.passenger), gb.GRB.MINIMIZE)\n"
    )
    check_code(objective)
    with pytest.raises(ObjectiveCodeError):
        check_code(objective, entry=PRIORITY_ENTRY)


HOSTILE = [
    ("import os\n" + LATENESS, "forbidden"),
    ("def priority(self, v, p):\n    return __import__('os').getpid()\n", "forbidden"),
    ("def priority(self, v, p):\n    return open('/etc/passwd')\n", "forbidden"),
    ("def priority(self, v, p):\n    exec('x = 1')\n    return 0\n", "forbidden"),
    ("def priority(self, v, p):\n    return eval('1')\n", "forbidden"),
    ("def priority(self, v, p):\n    return self.y[v, p]\n", "unknown_name"),
    ("def priority(self, v, p):\n    self.model.setObjective(0)\n    return 0\n", "unknown_name"),
    ("def priority(self, v, p):\n    return ().__class__\n", "forbidden"),
    ("def priority(self, v, p):\n    while True:\n        pass\n    return 0\n", "forbidden"),
    ("def priority(self, v, p):\n    f = lambda: 0\n    return 0\n", "forbidden"),
    ("def priority(self, v, p):\n    return self.taxi.__dict__\n", "forbidden"),
    ("def priority(self, v):\n    return 0\n", "forbidden"),
    ("def priority(self, v, p):\n    x = 1\n", "forbidden"),
    ("class A:\n    pass\n", "extraction"),
]


@pytest.mark.parametrize(("code", "kind"), HOSTILE)
def test_hostile_priority_is_refused(code: str, kind: str) -> None:
    verdict = check_priority(fenced(code))
    assert not verdict.ok
    assert verdict.error_kind == kind, verdict.message


@pytest.mark.parametrize(
    ("body", "kind"),
    [
        ("    for i in range(10 ** 9):\n        pass\n    return 0\n", "too_large"),
        ("    return 'far'\n", "type"),
        ("    return 1e308 * 10\n", "type"),
        ("    return 10 ** 400\n", "too_large"),
        ("    return self.taxi[v].arrival_time / 0\n", "type"),
        ("    if v > 10:\n        return 1\n", "type"),
    ],
)
def test_runtime_failures_are_verdicts(body: str, kind: str) -> None:
    verdict = check_priority(fenced("def priority(self, v, p):\n" + body))
    assert verdict.error_kind == kind, verdict.message


def test_nothing_is_executed(monkeypatch: pytest.MonkeyPatch, hand_scenario: Scenario) -> None:
    """Parsing and running a priority function never reaches exec or eval, and compile only to
    build a syntax tree (`ast.parse`)."""
    real_compile = builtins.compile

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("exec/eval must not be used")

    def parse_only(source: object, filename: object, mode: str, flags: int = 0, *a: object,
                   **kw: object) -> object:  # fmt: skip
        assert flags & ast.PyCF_ONLY_AST, "compile used to make code objects"
        return real_compile(source, filename, mode, flags, *a, **kw)  # type: ignore[call-overload]

    monkeypatch.setattr(builtins, "exec", refuse)
    monkeypatch.setattr(builtins, "eval", refuse)
    monkeypatch.setattr(builtins, "compile", parse_only)
    planner = PriorityPlanner(fenced(LATENESS))
    result = simulate(hand_scenario, planner)
    assert not planner.failures
    assert check_invariants(result) == []


# -------------------------------------------------------------------------------------------------
# the matcher


def _state(scenario: Scenario, time: int = 0) -> PlanningState:
    city = scenario.city
    from modevolve.sim.state import VehicleView

    views = tuple(
        VehicleView(v.id, v.start, max(v.available, time), False) for v in scenario.vehicles
    )
    return PlanningState(
        time, 0, 1, city, views, scenario.requests, frozenset(r.id for r in scenario.requests),
        frozenset(), "paper", scenario.horizon,
    )  # fmt: skip


def test_hand_case_best_pair(hand_scenario: Scenario) -> None:
    """Best pair first; the taxi that took a passenger is rescored from its drop-off."""
    prog = parse_priority_code(LATENESS)
    routes, calls = match(prog, AssignmentProblem.from_state(_state(hand_scenario)))
    # lateness: taxi 0 at zone 1 -> p0 (origin 1, t=10): -10; taxi 1 at zone 3 -> p2 (3, t=30):
    # -30 is the best pair. Taxi 1 then at zone 1 free at 30+200=230. Next best: taxi 0 -> p0
    # (-10); taxi 0 then at zone 2 free at 10+100=110 -> p1 (origin 2, t=20): 90; taxi 1 -> p1:
    # 230+100-20 = 310. So taxi 0 takes p0 then p1.
    assert routes == {1: (2,), 0: (0, 1)}
    assert calls == 6 + 2 + 1  # all pairs, then the taker's row over the open passengers


def test_fifo_rule(hand_scenario: Scenario) -> None:
    prog = parse_priority_code(LATENESS)
    routes, calls = match(
        prog, AssignmentProblem.from_state(_state(hand_scenario)), MatchSettings(rule="fifo")
    )
    assert routes == {0: (0, 1), 1: (2,)}
    assert calls == 6


def _reqs_and_vehicles() -> st.SearchStrategy[Scenario]:
    city = three_zone_city()
    z = city.zone_ids

    @st.composite
    def build(draw: st.DrawFn) -> Scenario:
        n_p = draw(st.integers(0, 9))
        n_c = draw(st.integers(1, 4))
        reqs = tuple(
            Request(
                i, draw(st.sampled_from(z)), draw(st.sampled_from(z)), draw(st.integers(0, 899))
            )
            for i in range(n_p)
        )
        vehs = tuple(
            Vehicle(i, draw(st.sampled_from(z)), draw(st.sampled_from([0, 0, 120, 700])))
            for i in range(n_c)
        )
        return Scenario(city, reqs, vehs, 900)

    return build()


class _Recording:
    """Wraps a planner and checks each plan routes every request exactly once."""

    def __init__(self, inner: object) -> None:
        self.inner = inner
        self.name = "recording"
        self.plans: list[dict[int, tuple[int, ...]]] = []

    def plan(self, state: PlanningState) -> Plan:
        plan = self.inner.plan(state)  # type: ignore[attr-defined]
        ids = sorted(pid for route in plan.routes.values() for pid in route)
        assert ids == sorted(q.id for q in state.requests)
        self.plans.append(dict(plan.routes))
        return plan


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_reqs_and_vehicles(), st.sampled_from(["best-pair", "fifo"]))
def test_every_passenger_exactly_once(scenario: Scenario, rule: str) -> None:
    planner = _Recording(PriorityPlanner(parse_priority_code(FIRST_JOB_WAIT), MatchSettings(rule)))
    result = simulate(scenario, planner)
    assert check_invariants(result) == []


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_reqs_and_vehicles())
def test_first_job_wait_fifo_equals_greedy(scenario: Scenario) -> None:
    """FIFO by (signed) first-job wait = nearest-available greedy, plan by plan."""
    ours = _Recording(PriorityPlanner(parse_priority_code(LATENESS), MatchSettings("fifo")))
    ref = _Recording(GreedyDispatcher())
    a, b = simulate(scenario, ours), simulate(scenario, ref)
    assert ours.plans == ref.plans
    assert a.total_wait_s == b.total_wait_s


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_reqs_and_vehicles())
def test_clipped_first_job_wait_fifo_equals_greedy_when_taxis_are_late(scenario: Scenario) -> None:
    """Every taxi free after every request: the clipped first-job wait max(reach - t, 0) has no
    ties at 0, and FIFO by it is greedy, plan by plan."""
    vehs = tuple(Vehicle(v.id, v.start, 900 + 10 * v.id) for v in scenario.vehicles)
    sc = Scenario(scenario.city, scenario.requests, vehs, scenario.horizon)
    ours = _Recording(PriorityPlanner(parse_priority_code(FIRST_JOB_WAIT), MatchSettings("fifo")))
    ref = _Recording(GreedyDispatcher())
    a, b = simulate(sc, ours), simulate(sc, ref)
    assert ours.plans == ref.plans
    assert a.records == b.records


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_reqs_and_vehicles(), st.sampled_from([LATENESS, SEED_CODE, FIRST_JOB_WAIT]))
def test_one_request_per_step_best_pair_equals_greedy(scenario: Scenario, code: str) -> None:
    """Requests 900 s apart (each served before the next is known): best pair = the request's
    earliest-arriving taxi (for the clipped wait only when no taxi is on time, so taxis start
    late here)."""
    reqs = tuple(
        Request(i, r.origin, r.destination, 900 * i + 5) for i, r in enumerate(scenario.requests)
    )
    vehs = scenario.vehicles
    if code is FIRST_JOB_WAIT:
        reqs = tuple(Request(r.id, r.origin, r.destination, 5) for r in reqs[:1])
        vehs = tuple(Vehicle(v.id, v.start, 300 + 10 * v.id) for v in vehs)
    sc = Scenario(scenario.city, reqs, vehs, 900 * max(len(reqs), 1))
    ours = simulate(sc, PriorityPlanner(parse_priority_code(code)))
    assert ours.records == simulate(sc, GreedyDispatcher()).records


def test_seed_program_is_nearest_available(small_nyc: Scenario) -> None:
    a = simulate(small_nyc, PriorityPlanner(SEED_CODE, MatchSettings("fifo")))
    b = simulate(small_nyc, GreedyDispatcher())
    assert a.records == b.records


def test_broken_function_falls_back_to_greedy(small_nyc: Scenario) -> None:
    code = "def priority(self, v, p):\n    return self.taxi[v + 1000].arrival_time\n"
    planner = PriorityPlanner(parse_priority_code(code))
    result = simulate(small_nyc, planner)
    assert check_invariants(result) == []
    assert planner.failures and all(v.error_kind == "type" for _, v in planner.failures)
    assert all(s.get("priority") == "fallback" for s in result.steps)
    assert result.records == simulate(small_nyc, GreedyDispatcher()).records
    assert planner.tally.rate() == 1.0


def test_step_work_cap(small_nyc: Scenario) -> None:
    code = (
        "def priority(self, v, p):\n"
        "    s = 0\n"
        "    for u in self.taxi:\n"
        "        for q in self.passenger:\n"
        "            s += self.taxi[u].arrival_time\n"
        "    return s\n"
    )
    planner = PriorityPlanner(parse_priority_code(code), MatchSettings(max_step_work=5_000))
    result = simulate(small_nyc, planner)
    assert check_invariants(result) == []
    assert planner.failures[0][1].error_kind == "too_large"


def test_scores_matrix_shape() -> None:
    ctx = probe_context(3, 4)
    scores = parse_priority_code(LATENESS).scores(ctx)
    assert scores.shape == (3, 4)
    assert np.isfinite(scores).all()


def test_match_settings_validated() -> None:
    with pytest.raises(ValueError):
        MatchSettings(rule="optimal")
