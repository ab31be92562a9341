"""`chain_proof`: what it proves holds on compiled costs, and it refuses what it cannot prove."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from modevolve.dispatch.assignment import code_zone_rows, step_bound, taxi_subset
from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.fleet_pruning import checked_chains
from modevolve.dispatch.objectives import MANUAL_OBJECTIVE_CODE
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.objective_code import parse_answer
from modevolve.objective_code.chain_proof import ChainProof, chain_proof, why_unproven
from modevolve.proposers.components import COMPONENTS

TAXI = "for v in self.taxi for p in self.passenger"
PICKUP = "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin]"
AVAIL = "self.taxi[v].arrival_time"
REQ = "self.passenger[p].arrTime"

#: Components the rules prove sorted along the chains (with a positive weight).
PROVEN = {
    "pickup_distance", "start_to_destination", "availability_delay", "load_square",
    "first_job_wait", "first_job_wait_sq", "availability_time", "trip_duration", "busy_taxi",
    "reach_time", "dropoff_time",
}  # fmt: skip


def program(body: str) -> CodeObjective:
    return CodeObjective.from_text(f"def dynamic_obj_func(self):\n{body}", "t")


def one_term(expr: str, weight: str = "2") -> str:
    return f"    c = {expr}\n    self.model.setObjective({weight} * c, gb.GRB.MINIMIZE)\n"


def component_code(name: str) -> str:
    comp = next(c for c in COMPONENTS if c.name == name)
    return comp.render({k: v[0] for k, v in comp.params})


def problem_of(seed: int, nv: int, npas: int, nz: int) -> AssignmentProblem:
    rng = np.random.default_rng(seed)
    tt = rng.integers(1, 900, size=(nz, nz))
    np.fill_diagonal(tt, 0)
    return AssignmentProblem(
        taxi_ids=np.arange(nv) + 10,
        start=rng.integers(0, nz, nv),
        available=rng.integers(0, 5, nv) * 300.0 if seed % 2 else rng.integers(0, 2000, nv) * 1.0,
        passenger_ids=np.arange(npas) + 100,
        origin=rng.integers(0, nz, npas),
        destination=rng.integers(0, nz, npas),
        request=rng.integers(0, 600, npas) * 1.0,
        tt=tt,
        zone_ids=tuple(range(nz)),
    )


@pytest.mark.parametrize("comp", [c.name for c in COMPONENTS])
def test_each_library_component(comp: str) -> None:
    """Proven exactly for the components that are sorted along the chains and row-local."""
    obj = program(one_term(component_code(comp)))
    assert (obj.chain_proof is not None) == (comp in PROVEN), why_unproven(obj.program)


def test_the_manual_objectives_and_the_benchmarks_evolved_code() -> None:
    for code in MANUAL_OBJECTIVE_CODE.values():
        assert chain_proof(parse_answer(code)) is not None
    evolved = CodeObjective.from_file("benchmarks/data/offline_best_nyc_s9.txt")
    assert evolved.chain_proof == ChainProof(
        8600.0, 1, pytest.approx(4.2355, abs=1e-3), zone_slope=8.5, zone_strict=True
    )  # 8.5 first-job wait; its busy-taxi indicator is 1 where arrival > every request


@pytest.mark.parametrize(
    ("name", "slope"),
    [("default", 1.0), ("first-job-wait", 1.0), ("temporal-utilization", 1.0), ("distance", 0.0)],
)
def test_the_manual_objectives_as_code_are_zone_separable(name: str, slope: float) -> None:
    proof = chain_proof(parse_answer(MANUAL_OBJECTIVE_CODE[name]))
    assert proof is not None and proof.zone_slope == slope and not proof.zone_strict


@pytest.mark.parametrize(
    ("coef", "slope", "strict"),
    [
        (f"max({AVAIL} + {PICKUP} - {REQ}, 0)", 1.0, False),
        (f"2 * max({AVAIL} - {REQ}, 0) + {PICKUP}", 2.0, False),
        (f"(1 if {AVAIL} > {REQ} else 0)", 0.0, True),
        (f"(3 if {AVAIL} >= {REQ} else 1)", 0.0, False),
        (f"max({PICKUP} - {REQ}, 0) + max({AVAIL} - {REQ}, 0) / 4", 0.25, False),
        (f"{PICKUP} * {PICKUP} + {AVAIL} * 0.5", 0.5, False),
        # not shown: the slope depends on the zone, a max that can switch, inexact values
        (f"{PICKUP} * {AVAIL}", None, False),
        (f"max({AVAIL} - {REQ} - {PICKUP}, 0)", None, False),
        (f"max({AVAIL} - 600, 0)", None, False),
        (f"0.1 * {AVAIL}", None, False),
        (f"{AVAIL} / 3", None, False),
        (f"max({AVAIL} - {REQ}, 0) ** 2", None, False),
        (f"(1 if {AVAIL} > {REQ} + {PICKUP} else 0)", None, False),
    ],
)
def test_zone_separable_forms(coef: str, slope: float | None, strict: bool) -> None:
    """`zone_slope`: g(zone, passenger) + slope * arrival_time on steps where every taxi is
    available no earlier than every request, shown by rules; refused where it is not so."""
    obj = program(f"    c = gb.quicksum(self.y[v, p] * ({coef}) {TAXI})\n"
                  "    self.model.setObjective(c, gb.GRB.MINIMIZE)\n")  # fmt: skip
    proof = obj.chain_proof
    assert proof is not None, why_unproven(obj.program)
    assert proof.zone_slope == slope
    if slope is not None:
        assert proof.zone_strict == strict


@pytest.mark.parametrize(
    "body",
    [
        # reads the fleet as a whole, or a taxi's identity
        one_term(f"gb.quicksum(self.y[v, p] * len(self.taxi) {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * self.taxi[v].id {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * v {TAXI})"),
        one_term(
            f"gb.quicksum(self.y[v, p] * min(self.taxi[u].arrival_time for u in self.taxi) {TAXI})"
        ),
        # later is cheaper: a negative weight, a decreasing term, a decreasing indicator
        one_term(f"gb.quicksum(self.y[v, p] * {AVAIL} {TAXI})", "-1"),
        one_term(f"gb.quicksum(self.y[v, p] * ({REQ} - {AVAIL}) {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * (1 if {AVAIL} < {REQ} else 0) {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * (0 if {AVAIL} > {REQ} else 1) {TAXI})"),
        # a growing term against a shrinking one, an unknown sign, a hidden overflow
        one_term(f"gb.quicksum(self.y[v, p] * ({AVAIL} - 2 * {AVAIL}) {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * ({AVAIL} - {REQ}) ** 2 {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * ({REQ} - 300) * {AVAIL} {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * {AVAIL} ** 5 {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * 1e400 {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * (1 if {AVAIL} ** 3 * 1e15 ** 9 > 5 else 0) {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * {AVAIL} / {REQ} {TAXI})"),
        # filters, non-loop statements, a load that is not the load square
        one_term(f"gb.quicksum(self.y[v, p] * {PICKUP} {TAXI} if {PICKUP} < 600)"),
        "    obj = 0\n    for v in self.taxi:\n        obj += gb.quicksum(self.y[v, p] * "
        f"{PICKUP} for p in self.passenger)\n    self.model.setObjective(obj, gb.GRB.MINIMIZE)\n",
        one_term(
            "gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 3 for v in self.taxi)"
        ),
        f"    c = gb.quicksum(self.y[v, p] * {AVAIL} {TAXI})\n"
        "    self.model.setObjective(-c, gb.GRB.MAXIMIZE)\n",
    ],
)
def test_what_the_rules_refuse(body: str) -> None:
    assert program(body).chain_proof is None


def test_an_overflow_behind_a_comparison_is_seen() -> None:
    """A comparison's 0/1 value is small, but its operands' bound counts too."""
    obj = program(
        one_term(f"gb.quicksum(self.y[v, p] * (1 if {AVAIL} ** 3 * 1e14 > 5 else 0) {TAXI})")
    )
    assert obj.chain_proof is not None
    assert obj.chain_proof.data_power == 3 and obj.chain_proof.holds_on(1e6, 0.0)
    assert not obj.chain_proof.holds_on(1e96, 0.0)
    assert not obj.chain_proof.holds_on(1e6, -1.0)  # a negative travel time


def test_the_forms_an_answer_takes() -> None:
    """Weights lists and zip, a literal sum, `+=`, .items() loops, nested sums, self.M."""
    bodies = [
        f"    a = gb.quicksum(self.y[v, p] * {PICKUP} {TAXI})\n"
        f"    b = gb.quicksum(self.y[v, p] * max({AVAIL} - {REQ}, 0) {TAXI})\n"
        "    weights = [1.5, 3]\n    costs = [a, b]\n"
        "    objective = sum(w * c for w, c in zip(weights, costs))\n"
        "    self.model.setObjective(objective, gb.GRB.MINIMIZE)\n",
        "    obj = 0\n"
        "    obj += gb.quicksum(self.y[v, p] * t.arrival_time for v, t in self.taxi.items() "
        "for p in self.passenger)\n"
        "    obj += 5 * gb.quicksum(gb.quicksum(self.y[v, p] * self.M for p in self.passenger) "
        "for v in self.taxi)\n    self.model.setObjective(obj / 2 + 7, gb.GRB.MINIMIZE)\n",
        "    taxis = list(self.taxi.keys())\n    passengers = list(self.passenger)\n"
        f"    c = gb.quicksum(self.y[v, p] * {PICKUP} for v in taxis for p in passengers)\n"
        "    self.model.setObjective(c, gb.GRB.MINIMIZE)\n",
        one_term(f"gb.quicksum(abs(max({AVAIL} - {REQ}, 0)) * self.y[v, p] * 10 ** 6 {TAXI})"),
        one_term(f"gb.quicksum(self.y[v, p] * -abs(min({REQ} - {AVAIL}, 0)) {TAXI})", "-1"),
    ]
    for body in bodies:
        obj = program(body)
        assert obj.chain_proof is not None, why_unproven(obj.program)


def generated(rng: np.random.Generator) -> str:
    """A random weighted sum of library components (weights of either sign)."""
    names = rng.choice(sorted(c.name for c in COMPONENTS), size=int(rng.integers(1, 4)))
    lines = [f"    c{i} = {component_code(n)}" for i, n in enumerate(names)]
    weights = [float(rng.choice([-1.0, 1.0]) * 10 ** rng.uniform(-1, 3)) for _ in names]
    total = " + ".join(f"{w!r} * c{i}" for i, w in enumerate(weights))
    return "\n".join(lines) + f"\n    self.model.setObjective({total}, gb.GRB.MINIMIZE)\n"


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 40), st.integers(1, 12), st.integers(1, 5))
def test_a_proof_holds_on_the_compiled_costs(seed: int, nv: int, npas: int, nz: int) -> None:
    """For every proven program: costs sorted along every chain, and compiled on a random
    subset of taxis the rows are bit for bit the whole fleet's (row-local), finite."""
    rng = np.random.default_rng(seed)
    obj = program(generated(rng))
    if obj.chain_proof is None:
        return
    problem = problem_of(seed, nv, npas, nz)
    assert obj.chain_proof.holds_on(step_bound(problem), float(problem.tt.min()))
    whole = obj.canonical(problem)
    assert checked_chains(whole, problem.start, problem.available)
    rows = np.sort(rng.choice(nv, size=int(rng.integers(1, nv + 1)), replace=False))
    part = obj.canonical(taxi_subset(problem, rows))
    assert np.array_equal(part.linear, np.asarray(whole.linear)[rows])
    assert part.is_uniform_square == whole.is_uniform_square


DATA = Path(__file__).resolve().parents[1] / "data"
CORPUS = sorted((DATA / "level1_corpus").glob("*.txt")) + sorted((DATA / "objectives").iterdir())


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.name)
def test_the_level1_corpus(path: Path) -> None:
    """Answers in the forms LLMs write: the prover never raises, and what it proves holds
    (sorted along the chains, the same rows on a subset of taxis) on random steps."""
    obj = CodeObjective.from_text(path.read_text(encoding="utf-8"), path.stem)
    if obj.chain_proof is None:
        return
    for seed in range(4):
        problem = problem_of(seed, 30, 7, 4)
        whole = obj.canonical(problem)
        assert checked_chains(whole, problem.start, problem.available)
        rows = np.arange(0, 30, 3)
        part = obj.canonical(taxi_subset(problem, rows))
        assert np.array_equal(part.linear, np.asarray(whole.linear)[rows])


def test_the_corpus_answers_in_the_papers_form_are_proven() -> None:
    """The corpus is built of hard forms (loops, dicts, maximise, pair products) that the rules
    leave to the whole-fleet compile; the answers in the paper's own form are proven."""
    proven = {
        p.name
        for p in CORPUS
        if CodeObjective.from_text(p.read_text(encoding="utf-8"), p.stem).chain_proof
    }
    paper_form = {"01_default_blueprint.txt", "02_first_job_wait.txt", "10_ride_length.txt"}
    assert paper_form | {"28_ternary_scale.txt"} <= proven  # a distance times a 0.5/1.5 factor
    assert "06_weights_list_zip.txt" in proven  # loops over `list(self.taxi.keys())`
    assert "23_quicksum_from_import.txt" not in proven  # prices a later taxi cheaper


def online_problem(seed: int, nv: int, npas: int, nz: int) -> AssignmentProblem:
    """An online step at t = 3600: requests up to t (some at t), taxis idle at t or busy."""
    rng = np.random.default_rng(seed)
    tt = rng.integers(1, 900, size=(nz, nz))
    np.fill_diagonal(tt, 0)
    idle = rng.random(nv) < 0.3
    return AssignmentProblem(
        taxi_ids=np.arange(nv) + 10, start=rng.integers(0, nz, nv),
        available=np.where(idle, 3600, 3600 + rng.integers(0, 1500, nv)),
        passenger_ids=np.arange(npas) + 100, origin=rng.integers(0, nz, npas),
        destination=rng.integers(0, nz, npas),
        request=3600 - rng.integers(0, 3, npas) * rng.integers(0, 400, npas),
        tt=tt, zone_ids=tuple(range(nz)), time=3600,
    )  # fmt: skip


SEPARABLE = [c.name for c in COMPONENTS if c.name not in {"load_square"}]


@settings(max_examples=120, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 40), st.integers(1, 12), st.integers(1, 5))
def test_zone_tables_are_the_compiled_costs(seed: int, nv: int, npas: int, nz: int) -> None:
    """Where a proof shows the zone-separable form and the step allows it, the zone tables
    (one compiled row per group, plus slope * available) are bit for bit the whole fleet's
    compiled costs; weights are multiples of 1/2 of either sign."""
    rng = np.random.default_rng(seed)
    names = rng.choice(SEPARABLE, size=int(rng.integers(1, 4)))
    lines = [f"    c{i} = {component_code(n)}" for i, n in enumerate(names)]
    lines.append(f"    c9 = {component_code('load_square')}")
    weights = [float(rng.integers(-40, 400)) / 2 for _ in names]
    total = " + ".join(f"{w!r} * c{i}" for i, w in enumerate(weights)) + " + 50 * c9"
    obj = program("\n".join(lines) + f"\n    self.model.setObjective({total}, gb.GRB.MINIMIZE)\n")
    problem = online_problem(seed, nv, npas, nz)
    tables = code_zone_rows(problem, obj)
    if obj.chain_proof is None or obj.chain_proof.zone_slope is None:
        assert tables is None
        return
    assert tables is not None  # online: every taxi available no earlier than every request
    (a, b, pos), w, constant, _ = tables
    whole = obj.canonical(problem)
    assert np.array_equal(np.asarray(whole.linear), a[pos] + b[:, None])
    assert w == whole.is_uniform_square == 50.0 and constant == whole.constant
    # a later step: the taxis later, some passengers gone, new ones (columns met before reused)
    keep = np.sort(rng.choice(npas, size=int(rng.integers(1, npas + 1)), replace=False))
    fresh = online_problem(seed + 1, nv, npas, nz)
    later = dataclasses.replace(
        problem,
        available=problem.available + 90,
        passenger_ids=np.r_[problem.passenger_ids[keep], fresh.passenger_ids + 1000],
        origin=np.r_[problem.origin[keep], fresh.origin],
        destination=np.r_[problem.destination[keep], fresh.destination],
        request=np.r_[problem.request[keep], fresh.request + 90],
        time=3690,
    )
    tables = code_zone_rows(later, obj)
    assert tables is not None
    (a, b, pos), _, _, _ = tables
    assert np.array_equal(np.asarray(obj.canonical(later).linear), a[pos] + b[:, None])
