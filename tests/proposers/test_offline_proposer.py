"""The offline proposer: format, determinism, operators W1/W2/W3, log-scale weights, library."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable

import numpy as np
import pytest

from modevolve.dispatch.problem import AssignmentProblem
from modevolve.objective_code import ObjectiveContext, check_answer, parse_answer
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE, ParentInfo
from modevolve.proposers import (
    COMPONENTS,
    OFFLINE_LABEL,
    OfflineProposer,
    ProposalRequest,
    Proposer,
    Term,
    read_terms,
    render_code,
)
from modevolve.proposers.components import BY_NAME, DEFAULT_TERMS, LIBRARIES, format_weight
from modevolve.proposers.offline import improve, innovate, random_terms
from modevolve.sim import PlanningState

MakeRequest = Callable[..., ProposalRequest]
DEFAULT_PARENT = ParentInfo(DEFAULT_OBJECTIVE_CODE, None, "default")
LLM_PARENT = ParentInfo(
    "def dynamic_obj_func(self):\n"
    "    cost = gb.quicksum(self.y[v, p] * 2 for v in self.taxi for p in self.passenger)\n"
    "    self.model.setObjective(cost, gb.GRB.MINIMIZE)\n",
    3.2,
    "an LLM's objective",
)


def _terms(text: str) -> tuple[Term, ...]:
    terms = read_terms(json.loads(text)["obj_code"])
    assert terms is not None
    return terms


def test_is_a_labelled_proposer(make_request: MakeRequest) -> None:
    prop = OfflineProposer(3)
    assert isinstance(prop, Proposer)
    assert prop.label == OFFLINE_LABEL == "offline proposer (no LLM)"
    answer = prop.propose(make_request())
    assert answer.proposer == OFFLINE_LABEL and answer.ok and not answer.cached
    doc = json.loads(answer.text)
    assert set(doc) == {"obj_description", "obj_code"}
    assert doc["obj_description"].startswith(f"[{OFFLINE_LABEL}]")
    assert doc["obj_code"].startswith("def dynamic_obj_func(self):")


def test_deterministic(make_request: MakeRequest) -> None:
    for op, parent in (("W1", None), ("W2", DEFAULT_PARENT), ("W3", DEFAULT_PARENT)):
        req = make_request(op, parent, individual=2, step=1, sample=1, rng_seed=7)
        a = OfflineProposer(5).propose(req).text
        assert a == OfflineProposer(5).propose(req).text
        texts = {
            OfflineProposer(s).propose(make_request(op, parent, individual=i)).text
            for s in range(4)
            for i in range(3)
        }
        assert len(texts) >= 8  # seeds and individuals give different answers


def test_every_answer_passes_the_checker(make_request: MakeRequest) -> None:
    prop = OfflineProposer(11)
    parents = [None, DEFAULT_PARENT, LLM_PARENT]
    n = 0
    for seed in range(12):
        for op in ("W1", "W2", "W3"):
            parent = parents[seed % 3] if op != "W1" else None
            answer = prop.propose(make_request(op, parent, individual=seed, step=seed % 2))
            program = parse_answer(answer.text)
            assert program is not None
            n += 1
            if parent is not None and parent is not LLM_PARENT:
                parents.append(ParentInfo(json.loads(answer.text)["obj_code"], 1.0, ""))
    assert n == 36


def test_every_component_passes_the_checker() -> None:
    for comp in COMPONENTS:
        for values in _param_grid(comp.params):
            code = render_code((Term(comp.name, 1.0, values),))
            parse_answer(json.dumps({"obj_description": comp.name, "obj_code": code}))


def _param_grid(
    params: tuple[tuple[str, tuple[int, ...]], ...],
) -> list[tuple[tuple[str, int], ...]]:
    grid: list[tuple[tuple[str, int], ...]] = [()]
    for key, values in params:
        grid = [(*g, (key, v)) for g in grid for v in values]
    return grid


def test_reads_its_own_code_and_the_default() -> None:
    assert read_terms(DEFAULT_OBJECTIVE_CODE) == tuple(Term(n, w) for n, w in DEFAULT_TERMS)
    rng = np.random.default_rng(0)
    for _ in range(50):
        terms = random_terms(rng)
        assert read_terms(render_code(terms)) == terms
    assert read_terms(LLM_PARENT.code) is None
    assert read_terms(DEFAULT_OBJECTIVE_CODE.replace("weights = [1, 1, 1, 100]", "")) is None


def test_w1_draws(make_request: MakeRequest) -> None:
    rng = np.random.default_rng(1)
    draws = [random_terms(rng) for _ in range(300)]
    assert all(2 <= len(t) <= 5 for t in draws)
    assert all(len({x.name for x in t}) == len(t) for t in draws)
    with_load = sum(any(x.component.group == "load" for x in t) for t in draws)
    assert 0.8 <= with_load / len(draws) < 1.0
    used = {x.name for t in draws for x in t}
    assert used == {c.name for c in LIBRARIES["paper"]}  # the paper preset's library
    best = {x.name for _ in range(300) for x in random_terms(rng, "best")}
    assert best == set(BY_NAME)


def test_w2_keeps_at_least_half_of_the_parent() -> None:
    rng = np.random.default_rng(2)
    for _ in range(200):
        parent = random_terms(rng)
        child = improve(parent, rng)
        kept = {t.name for t in parent} & {t.name for t in child}
        assert len(kept) >= math.ceil(len(parent) / 2)
        assert len(child) <= 5 and len({t.name for t in child}) == len(child)


def test_w2_through_the_proposer(make_request: MakeRequest) -> None:
    parent_terms = read_terms(DEFAULT_OBJECTIVE_CODE)
    assert parent_terms is not None
    for i in range(20):
        answer = OfflineProposer(0).propose(make_request("W2", DEFAULT_PARENT, individual=i))
        names = {t.name for t in _terms(answer.text)}
        assert len(names & {t.name for t in parent_terms}) >= 2
        assert not answer.notes


def test_w2_perturbs_weights_log_normally() -> None:
    rng = np.random.default_rng(3)
    parent = tuple(Term(n, w) for n, w in DEFAULT_TERMS)
    ratios = []
    for _ in range(400):
        child = {t.name: t.weight for t in improve(parent, rng)}
        ratios += [math.log(child[t.name] / t.weight) for t in parent if t.name in child]
    r = np.array(ratios)
    assert abs(r.mean()) < 0.1
    assert 0.35 < r.std() < 0.75


def test_w3_adds_components() -> None:
    rng = np.random.default_rng(4)
    for _ in range(200):
        parent = random_terms(rng)
        child = innovate(parent, rng)
        names = {t.name for t in child}
        assert names - {t.name for t in parent}, "W3 must add a component"
        assert names & {t.name for t in parent}, "W3 keeps part of the parent"
        assert 2 <= len(child) <= 5 and len(names) == len(child)


def test_unreadable_parent_is_answered_as_w1(make_request: MakeRequest) -> None:
    for op in ("W2", "W3"):
        answer = OfflineProposer(0).propose(make_request(op, LLM_PARENT))
        assert answer.notes and "answered as W1" in answer.notes[0]
        assert "W1 new combination (parent unreadable" in json.loads(answer.text)["obj_description"]
        parse_answer(answer.text)


def test_weights_are_drawn_on_a_log_scale() -> None:
    rng = np.random.default_rng(5)
    by_name: dict[str, list[float]] = {}
    for _ in range(800):
        for t in random_terms(rng):
            by_name.setdefault(t.name, []).append(math.log10(t.weight))
    for name, logs in by_name.items():
        lo, hi = BY_NAME[name].log10_weight
        arr = np.array(logs)
        assert arr.min() >= lo - 0.05 and arr.max() <= hi + 0.05, name
        if len(arr) > 100 and hi - lo >= 1.5:
            # uniform in log10: each decade of the range is hit about equally often
            mid = (lo + hi) / 2
            share = float((arr < mid).mean())
            assert 0.35 < share < 0.65, (name, share)
    load = np.array(by_name["load_square"])
    time = np.array(by_name["first_job_wait"])
    assert np.median(load) - np.median(time) > 2.5  # load weights orders of magnitude above


def test_library_has_the_known_good_objective() -> None:
    assert {"first_job_wait", "load_square", "pickup_distance", "availability_delay"} <= set(
        BY_NAME
    )
    good = (Term("first_job_wait", 1.0), Term("load_square", 1e4))
    code = render_code(good)
    assert "weights = [1, 10000]" in code
    parse_answer(json.dumps({"obj_description": "first-job wait", "obj_code": code}))
    lo, hi = BY_NAME["load_square"].log10_weight
    assert lo <= 4 <= hi
    lo, hi = BY_NAME["first_job_wait"].log10_weight
    assert lo <= 0 <= hi


def test_format_weight() -> None:
    assert [format_weight(w) for w in (1e4, 0.01234, 1.55, 123456789.0, 2e-5)] == [
        "10000",
        "0.012",
        "1.6",
        "1.2e+08",
        "2e-05",
    ]


@pytest.mark.parametrize("bad", [-1, 1.5])
def test_bad_seed(bad: object) -> None:
    with pytest.raises(ValueError, match="seed"):
        OfflineProposer(bad)  # type: ignore[arg-type]


def test_every_component_builds_on_a_real_step(state: PlanningState) -> None:
    """Each component compiled into the solver IR on part of NYC S2 step 0 (10 passengers,
    20 taxis; every parameter value on the small probe step)."""
    part = dataclasses.replace(state, requests=state.requests[:10], vehicles=state.vehicles[:20])
    context = ObjectiveContext.from_problem(AssignmentProblem.from_state(part))
    for comp in COMPONENTS:
        for k, values in enumerate(_param_grid(comp.params)):
            code = render_code((Term(comp.name, 1.0, values), Term("load_square", 1e4)))
            text = json.dumps({"obj_description": comp.name, "obj_code": code})
            verdict = check_answer(text, context if k == 0 else None)
            assert verdict.ok, (comp.name, values, verdict.message)


def test_chaining_stays_small() -> None:
    """The quadratic chaining term has at most one product per (consecutive pair, taxi)."""
    comp = BY_NAME["dropoff_pickup_chaining"]
    assert comp.group == "pair" and comp.prior <= 0.25
    assert "zip(sorted(" in comp.template and ")[1:])" in comp.template
    # 100 passengers x 100 taxis: at most 99 consecutive pairs x 100 taxis < 20000 products
    assert 99 * 100 < 20_000
