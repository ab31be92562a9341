"""The vectorising compiler against the scalar interpreter (the reference semantics).

For every 0/1 assignment x, `vectorize(program, ctx).value(x)` must equal the numeric
interpreter's value of the program at y = x (negated when maximised), on random small steps, on
the paper's answers, on the level-1 corpus and on random programs in the paper's format.
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modevolve.objective_code import ObjectiveCodeError, ObjectiveContext, parse_answer, parse_code
from modevolve.objective_code.vectorize import NotVectorizable, StepArrays, vectorize
from modevolve.objective_code.vectorize_step import StepProblem

DATA = Path(__file__).resolve().parents[1] / "data"
CORPUS = sorted((DATA / "level1_corpus").glob("*.txt"))
PAPER = sorted((DATA / "objectives").iterdir())
#: Corpus files that are expected not to vectorise (none at these sizes).
NOT_VECTORIZED: dict[str, str] = {}
SETTINGS = settings(
    max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)


# ------------------------------------------------------------------------------------------------
# helpers


def random_context(rng: random.Random, nv: int | None = None, npas: int | None = None):
    """2-6 taxis, 1-7 passengers on 1-4 zones (duplicates, zero travel times, ties)."""
    nv = rng.randint(2, 6) if nv is None else nv
    npas = rng.randint(1, 7) if npas is None else npas
    nz = rng.randint(1, 4)
    zones = rng.sample(range(1, 40), nz)
    matrix = [
        [0 if i == j else rng.choice([0, 30, rng.randint(1, 900)]) for j in range(nz)]
        for i in range(nz)
    ]
    tids = rng.sample(range(1, 60), nv)
    pids = rng.sample(range(100, 160), npas)
    taxis = [(t, rng.choice(zones), rng.choice([0, 40, rng.randint(0, 400)])) for t in tids]
    passengers = [
        (p, rng.choice(zones), rng.choice(zones), rng.choice([0, 40, rng.randint(0, 400)]))
        for p in pids
    ]
    frac = rng.random() < 0.3  # fractional times and travel times (as from_problem gives)
    if frac:
        matrix = [[x * 1.25 for x in row] for row in matrix]
        taxis = [(t, z, a + 0.5) for t, z, a in taxis]
    M = rng.choice([1000, 100_000])
    return ObjectiveContext.build(taxis, passengers, matrix, zones, M=M, cast_int=not frac)


def assignments(rng: random.Random, nv: int, npas: int, n: int = 5) -> list[np.ndarray]:
    out = []
    for k in range(n):
        x = np.zeros((nv, npas))
        if k % 2 == 0:
            for p in range(npas):
                x[rng.randrange(nv), p] = 1
        else:
            x = np.array([[float(rng.random() < 0.45) for _ in range(npas)] for _ in range(nv)])
        out.append(x)
    out.append(np.ones((nv, npas)))
    return out


def assert_matches(program, ctx: ObjectiveContext, rng: random.Random, n: int = 5) -> None:
    canon = vectorize(program, ctx)
    maximised = any("maximised" in note for note in canon.notes)
    for x in assignments(rng, len(ctx.taxis), len(ctx.passengers), n):
        y = {(t.id, q.id): float(x[t.index, q.index]) for t in ctx.taxis for q in ctx.passengers}
        want = program.value(ctx.with_y(y))
        want = -want if maximised else want
        got = canon.value(x)
        assert got == pytest.approx(want, rel=1e-9, abs=1e-9), (got, want, x)


# ------------------------------------------------------------------------------------------------
# the corpus and the paper's answers


def test_corpus_is_large_enough_and_checked() -> None:
    assert len(CORPUS) >= 30
    for path in CORPUS:
        program = parse_answer(path.read_text(encoding="utf-8"))
        verdict = program.verdict()
        assert verdict.ok, (path.name, verdict.message)


@pytest.mark.parametrize("path", CORPUS + PAPER, ids=lambda p: p.name)
def test_file_matches_the_interpreter(path: Path) -> None:
    program = parse_answer(path.read_text(encoding="utf-8"))
    rng = random.Random(path.name)
    for _ in range(6):
        ctx = random_context(rng)
        if path.name in NOT_VECTORIZED:
            with pytest.raises(NotVectorizable):
                vectorize(program, ctx)
            return
        assert_matches(program, ctx, rng)


def test_corpus_vectorizes_at_90_percent() -> None:
    ctx = random_context(random.Random(3), 5, 6)
    ok = 0
    for path in CORPUS:
        try:
            vectorize(parse_answer(path.read_text(encoding="utf-8")), ctx)
            ok += 1
        except NotVectorizable:
            pass
    assert ok >= 0.9 * len(CORPUS)


@SETTINGS
@given(st.integers(0, 10**9), st.sampled_from(CORPUS + PAPER))
def test_random_steps(seed: int, path: Path) -> None:
    rng = random.Random(seed)
    program = parse_answer(path.read_text(encoding="utf-8"))
    assert_matches(program, random_context(rng), rng)


def test_default_objective_structure() -> None:
    program = parse_answer((DATA / "objectives" / "default_blueprint.json").read_text())
    ctx = random_context(random.Random(1), 4, 5)
    canon = vectorize(program, ctx)
    assert canon.is_separable and canon.n_pairs == 0
    assert canon.is_uniform_square == pytest.approx(100.0)
    assert program.notes == tuple(n for n in canon.notes if n in program.notes)


# ------------------------------------------------------------------------------------------------
# load-square spellings: one LoadTerm, never pairs

LOAD = "gb.quicksum(self.y[v, p] for p in self.passenger.keys())"
SQUARES = {
    "pow": f"cost = gb.quicksum({LOAD} ** 2 for v in self.taxi.keys())",
    "product": f"cost = gb.quicksum({LOAD} * {LOAD} for v in self.taxi.keys())",
    "variable": (
        f"cost = 0\n    for v in self.taxi.keys():\n        n = {LOAD}\n        cost += n * n"
    ),
    "double_sum": (
        "cost = gb.quicksum(self.y[v, p] * self.y[v, q] for v in self.taxi.keys() "
        "for p in self.passenger.keys() for q in self.passenger.keys())"
    ),
    "pairs_p_lt_q": (
        "cost = gb.quicksum(self.y[v, p] * self.y[v, q] for v in self.taxi "
        "for p in self.passenger for q in self.passenger if p < q)"
    ),
    "pairs_loop_ne": (
        "cost = 0\n    for v in self.taxi:\n        for p in self.passenger:\n"
        "            for q in self.passenger:\n                if p != q:\n"
        "                    cost += self.y[v, p] * self.y[v, q]"
    ),
    "shifted": f"cost = gb.quicksum(({LOAD} - 1.5) ** 2 for v in self.taxi.keys())",
    "dict": (
        f"load = {{v: {LOAD} for v in self.taxi.keys()}}\n"
        "    cost = gb.quicksum(load[v] ** 2 for v in self.taxi.keys())"
    ),
    "y_sum": "cost = gb.quicksum(self.y.sum(v, '*') ** 2 for v in self.taxi.keys())",
    "append": (
        "terms = []\n    for v in self.taxi.keys():\n"
        f"        terms.append({LOAD} * {LOAD})\n    cost = gb.quicksum(terms)"
    ),
}


def _objective(body: str, sense: str = "MINIMIZE") -> str:
    return (
        f"def dynamic_obj_func(self):\n    {body}\n"
        f"    self.model.setObjective(cost, gb.GRB.{sense})\n"
    )


@pytest.mark.parametrize("name", sorted(SQUARES))
def test_square_spellings_are_one_load_term(name: str) -> None:
    program = parse_code(_objective(SQUARES[name]))
    rng = random.Random(name)
    for _ in range(4):
        ctx = random_context(rng)
        canon = vectorize(program, ctx)
        assert len(canon.loads) == 1 and canon.loads[0].op == "square"
        assert canon.n_pairs == 0
        assert_matches(program, ctx, rng)


def test_hinge_is_a_max_load_term() -> None:
    program = parse_code(
        _objective(f"cost = gb.quicksum(gb.max_({LOAD} - 2, 0) for v in self.taxi.keys())")
    )
    canon = vectorize(program, random_context(random.Random(2), 3, 6))
    assert [t.op for t in canon.loads] == ["max"] and canon.n_pairs == 0


def test_chaining_gives_pairs() -> None:
    program = parse_answer(
        (DATA / "objectives" / "sequential_chaining_python_fence.txt").read_text()
    )
    ctx = random_context(random.Random(5), 3, 4)
    canon = vectorize(program, ctx)
    assert canon.n_pairs > 0 or not np.any(canon.linear)


def test_maximised_objective_is_negated() -> None:
    body = "cost = gb.quicksum(self.y[v, p] * 3 for v in self.taxi for p in self.passenger)"
    ctx = random_context(random.Random(4), 3, 3)
    lo = vectorize(parse_code(_objective(body)), ctx)
    hi = vectorize(parse_code(_objective(body, "MAXIMIZE")), ctx)
    assert np.allclose(lo.linear, -hi.linear)
    assert any("maximised" in n for n in hi.notes)


# ------------------------------------------------------------------------------------------------
# what falls back to the scalar interpreter

FALLBACK = {
    "if_on_y": (
        "cost = 0\n    for v in self.taxi:\n        for p in self.passenger:\n"
        "            if self.y[v, p] > 0:\n                cost += 1"
    ),
    "python_max_of_y": (
        "cost = gb.quicksum(max(self.y[v, p], 0) for v in self.taxi for p in self.passenger)"
    ),
    "max_of_non_load": (
        "cost = gb.quicksum(gb.max_(self.y[v, p] * 3 - 1, 0) "
        "for v in self.taxi for p in self.passenger)"
    ),
    "cubic": (
        "cost = gb.quicksum(self.y[v, p] * self.y[v, p] * self.y[v, q] for v in self.taxi "
        "for p in self.passenger for q in self.passenger)"
    ),
    "division_by_zero": (
        "cost = gb.quicksum(self.y[v, p] / (self.taxi[v].arrival_time - self.taxi[v].arrival_time)"
        " for v in self.taxi for p in self.passenger)"
    ),
    "loop_value_after_loop": (
        "for v in self.taxi:\n        last = self.taxi[v].arrival_time\n"
        "    cost = gb.quicksum(self.y[v, p] * last for v in self.taxi for p in self.passenger)"
    ),
    "break": ("cost = 0\n    for v in self.taxi:\n        cost += self.y[v, 150]\n        break"),
    "loop_carried": (
        "cost = 0\n    prev = 0\n    for v in self.taxi:\n"
        "        cost += prev * self.y[v, 150]\n        prev = self.taxi[v].arrival_time"
    ),
    "divide_by_y": (
        "cost = gb.quicksum(1 / self.y[v, p] for v in self.taxi for p in self.passenger)"
    ),
}


@pytest.mark.parametrize("name", sorted(FALLBACK))
def test_not_vectorizable(name: str) -> None:
    program = parse_code(_objective(FALLBACK[name]))
    ctx = _renumbered(random_context(random.Random(name), 3, 3))
    with pytest.raises(NotVectorizable) as err:
        vectorize(program, ctx)
    assert err.value.reason


def test_masked_division_is_exact() -> None:
    body = (
        "cost = gb.quicksum(self.y[v, p] * (100 / self.distMatrix[self.taxi[v].start_pos]"
        "[self.passenger[p].origin] if self.distMatrix[self.taxi[v].start_pos]"
        "[self.passenger[p].origin] > 0 else 7) for v in self.taxi for p in self.passenger)"
    )
    program = parse_code(_objective(body))
    rng = random.Random(9)
    for _ in range(5):
        assert_matches(program, random_context(rng), rng)


# ------------------------------------------------------------------------------------------------
# differential: where the interpreter refuses, the vectoriser must not return a result

TRICKY = {
    "view_index": "taxis = self.taxi.keys()\n    cost = self.y[taxis[0], 150]",
    "missing_id": "cost = gb.quicksum(self.y[0, p] for p in self.passenger)",
    "div_arrival": (
        "cost = gb.quicksum(self.y[v, p] * 100 / self.taxi[v].arrival_time for v in "
        "self.taxi for p in self.passenger)"
    ),
    "top_div0": "x = 1 / 0\n    cost = x",
    "log0": (
        "cost = gb.quicksum(self.y[v, p] * math.log(self.taxi[v].arrival_time) for v "
        "in self.taxi for p in self.passenger)"
    ),
    "max_empty": (
        "cost = max([]) + gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)"
    ),
    "int_str": (
        "cost = int('3') * gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)"
    ),
    "round_nd": (
        "cost = gb.quicksum(self.y[v, p] * round(self.taxi[v].arrival_time / 7, 2) "
        "for v in self.taxi for p in self.passenger)"
    ),
    "len_zip": "cost = len(zip([1], [2]))",
    "y_single": "cost = gb.quicksum(self.y[v] for v in self.taxi)",
    "y_swapped": "cost = gb.quicksum(self.y[p, v] for v in self.taxi for p in self.passenger)",
    "minargs": (
        "cost = gb.quicksum(self.y[v, p] * min(self.taxi[v].arrival_time, "
        "self.passenger[p].arrTime, 100) for v in self.taxi for p in self.passenger)"
    ),
    "gbmax_list": (
        "cost = gb.quicksum(self.y[v, p] * gb.max_([self.taxi[v].arrival_time, "
        "self.passenger[p].arrTime], constant=50) for v in self.taxi for p in "
        "self.passenger)"
    ),
    "gbmin_load": (
        "cost = gb.quicksum(gb.min_(gb.quicksum(self.y[v, p] for p in "
        "self.passenger) - 1, constant=2) for v in self.taxi)"
    ),
    "neg_qs": (
        "cost = -gb.quicksum(self.y[v, p] * self.passenger[p].arrTime for v in "
        "self.taxi for p in self.passenger)"
    ),
    "no_sense": (
        "cost = gb.quicksum(self.y[v, p] for v in self.taxi for p in "
        "self.passenger)\n    self.model.setObjective(cost)\n    cost = 0"
    ),
    "kw_sense": (
        "cost = gb.quicksum(self.y[v, p] for v in self.taxi for p in "
        "self.passenger)\n    self.model.setObjective(sense=gb.GRB.MAXIMIZE, "
        "expr=cost)\n    cost = 1"
    ),
    "values_recs": (
        "cost = gb.quicksum(self.y[t.id, q.id] * (t.index - q.index) for t in "
        "self.taxi.values() for q in self.passenger.values())"
    ),
    "ids_ne": (
        "cost = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger if v != p)"
    ),
    "not_cond": (
        "cost = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger "
        "if not self.taxi[v].arrival_time > self.passenger[p].arrTime)"
    ),
    "chain_cmp": (
        "cost = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger "
        "if 0 < self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] < "
        "300)"
    ),
    "count_sum": (
        "n = sum(1 for p in self.passenger if self.passenger[p].arrTime > 100)\n    "
        "cost = n * gb.quicksum(self.y[v, p] for v in self.taxi for p in "
        "self.passenger)"
    ),
    "any_all": (
        "a = any(self.taxi[v].arrival_time > 100 for v in self.taxi)\n    b = "
        "all(self.passenger[p].arrTime >= 0 for p in self.passenger)\n    cost = (2 "
        "if a else 1) * (3 if b else 1) * gb.quicksum(self.y[v, p] for v in "
        "self.taxi for p in self.passenger)"
    ),
    "continue_first": (
        "first = list(self.taxi.keys())[0]\n    cost = 0\n    for v in self.taxi:\n     "
        "   if v == first:\n            continue\n        for p in self.passenger:\n    "
        "        cost += self.y[v, p] * 2"
    ),
    "pow_fn": (
        "cost = gb.quicksum(self.y[v, p] * pow(self.taxi[v].arrival_time, 2) / 1000 "
        "for v in self.taxi for p in self.passenger)"
    ),
    "str_dict": (
        "w = {'pickup': 1.5, 'load': 10}\n    c1 = gb.quicksum(self.y[v, p] * "
        "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] for v in "
        "self.taxi for p in self.passenger)\n    c2 = "
        "gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 2 for v in "
        "self.taxi)\n    w['load'] += 5\n    cost = w['pickup'] * c1 + w['load'] * c2"
    ),
    "idx_loop": (
        "costs = [gb.quicksum(self.y[v, p] for v in self.taxi for p in "
        "self.passenger), gb.quicksum(self.y[v, p] * self.passenger[p].arrTime for v "
        "in self.taxi for p in self.passenger)]\n    weights = [3, 0.5]\n    cost = 0\n "
        "   for i in range(len(costs)):\n        cost += weights[i] * costs[i]"
    ),
    "bigm_complement": (
        "cost = gb.quicksum(self.M * (1 - self.y[v, p]) for v in self.taxi for p in self.passenger)"
    ),
    "total_sq": (
        "cost = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger) ** 2"
    ),
    "zip_twice": (
        "z = zip([1, 2], [3, 4])\n    a = sum(x * y for x, y in z)\n    b = sum(x for "
        "x, y in z)\n    cost = (a + b) * gb.quicksum(self.y[v, p] for v in self.taxi "
        "for p in self.passenger)"
    ),
    "record_eq": (
        "cost = gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger "
        "if self.taxi[v].start_pos == self.passenger[p])"
    ),
    "bool_arith": (
        "cost = gb.quicksum(self.y[v, p] * ((self.taxi[v].arrival_time > 50) + "
        "(self.passenger[p].arrTime > 50)) for v in self.taxi for p in "
        "self.passenger)"
    ),
    "floordiv_mod": (
        "cost = gb.quicksum(self.y[v, p] * (self.taxi[v].arrival_time // 60 + "
        "self.passenger[p].arrTime % 7) for v in self.taxi for p in self.passenger)"
    ),
    "mod_zero": (
        "cost = gb.quicksum(self.y[v, p] * (self.passenger[p].arrTime % "
        "self.taxi[v].arrival_time) for v in self.taxi for p in self.passenger)"
    ),
    "sqrt_neg": (
        "cost = gb.quicksum(self.y[v, p] * (self.passenger[p].arrTime - 200) ** 0.5 "
        "for v in self.taxi for p in self.passenger)"
    ),
    "linexpr_max": (
        "e = gb.LinExpr()\n    cost = max(e, 0) + gb.quicksum(self.y[v, p] for v in "
        "self.taxi for p in self.passenger)"
    ),
    "y_pow3": ("cost = gb.quicksum(self.y[v, p] ** 3 for v in self.taxi for p in self.passenger)"),
    "y_sq": (
        "cost = gb.quicksum(self.y[v, p] ** 2 * 4 for v in self.taxi for p in self.passenger)"
    ),
    "y_times_y_same": (
        "cost = gb.quicksum(self.y[v, p] * self.y[v, p] for v in self.taxi for p in self.passenger)"
    ),
    "cross_taxi_pairs": (
        "cost = gb.quicksum(self.y[v, p] * self.y[w, p] for v in self.taxi for w in "
        "self.taxi for p in self.passenger if v < w)"
    ),
    "sorted_ids": (
        "ts = sorted(self.taxi.keys())\n    cost = gb.quicksum(self.y[ts[i], p] * i "
        "for i in range(len(ts)) for p in self.passenger)"
    ),
    "dict_get": (
        "arr = {v: self.taxi[v].arrival_time for v in self.taxi if "
        "self.taxi[v].arrival_time > 40}\n    cost = gb.quicksum(self.y[v, p] * "
        "arr.get(v, 7) for v in self.taxi for p in self.passenger)"
    ),
    "dict_missing": (
        "arr = {v: self.taxi[v].arrival_time for v in self.taxi if "
        "self.taxi[v].arrival_time > 40}\n    cost = gb.quicksum(self.y[v, p] * "
        "arr[v] for v in self.taxi for p in self.passenger)"
    ),
    "dict_in": (
        "arr = {v: 1 for v in self.taxi if self.taxi[v].arrival_time > 40}\n    cost "
        "= gb.quicksum(self.y[v, p] * (5 if v in arr else 1) for v in self.taxi for "
        "p in self.passenger)"
    ),
    "dict_values_sum": (
        "arr = {v: self.taxi[v].arrival_time for v in self.taxi}\n    tot = "
        "sum(arr.values())\n    cost = tot * gb.quicksum(self.y[v, p] for v in "
        "self.taxi for p in self.passenger)"
    ),
    "len_append": (
        "lst = []\n    for v in self.taxi:\n        if self.taxi[v].arrival_time > "
        "40:\n            lst.append(v)\n    cost = len(lst) * gb.quicksum(self.y[v, "
        "p] for v in self.taxi for p in self.passenger)"
    ),
    "listcomp_filter": (
        "busy = [v for v in self.taxi if self.taxi[v].arrival_time > 40]\n    cost = "
        "gb.quicksum(self.y[v, p] for v in busy for p in self.passenger)"
    ),
    "max_gen_masked": (
        "m = max((self.taxi[v].arrival_time for v in self.taxi if "
        "self.taxi[v].arrival_time < 0), default=-1)\n    cost = m * "
        "gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)"
    ),
    "loop_reassign": (
        "cost = 0\n    for v in self.taxi:\n        x = self.taxi[v].arrival_time\n     "
        "   x = x * 2\n        for p in self.passenger:\n            cost += x * "
        "self.y[v, p]"
    ),
    "acc_times": (
        "cost = 1\n    for v in self.taxi:\n        cost *= 2\n    cost = cost * "
        "gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)"
    ),
    "empty_quicksum": (
        "cost = gb.quicksum([]) + gb.quicksum(self.y[v, p] for v in self.taxi for p "
        "in self.passenger)"
    ),
    "nested_gen_outer_dep": (
        "cost = gb.quicksum(gb.quicksum(self.y[v, p] * "
        "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] for p in "
        "self.passenger if self.passenger[p].arrTime >= self.taxi[v].arrival_time) "
        "for v in self.taxi)"
    ),
    "inf_const": (
        "cost = gb.quicksum(self.y[v, p] * min(self.taxi[v].arrival_time, math.inf) "
        "for v in self.taxi for p in self.passenger)"
    ),
    "y_items": (
        "cost = gb.quicksum(var * self.distMatrix[self.taxi[v].start_pos]"
        "[self.passenger[p].origin] for (v, p), var in self.y.items())"
    ),
    "y_keys": (
        "cost = gb.quicksum(self.y[v, p] * self.passenger[p].arrTime for v, p in self.y.keys()) "
        "+ len(self.y)"
    ),
    "pairs_list": (
        "pairs = [(v, p) for v in self.taxi for p in self.passenger "
        "if self.taxi[v].arrival_time <= self.passenger[p].arrTime]\n"
        "    cost = gb.quicksum(self.y[v, p] * 2 for v, p in pairs) + len(pairs)"
    ),
    "list_plus_eq": (
        "costs = []\n    alias = costs\n"
        "    costs += [gb.quicksum(self.y[v, p] for v in self.taxi for p in self.passenger)]\n"
        "    alias += [gb.quicksum(self.y[v, p] * 3 for v in self.taxi for p in self.passenger)]\n"
        "    cost = sum(costs)"
    ),
    "continue_in_concrete_loop": (
        "cost = 0\n    for v in self.taxi:\n        for k in range(3):\n"
        "            if self.taxi[v].arrival_time > 40 * k:\n                continue\n"
        "            cost += k * self.y[v, 150]\n        cost += self.y[v, 150]"
    ),
    "nested_dict_comp": (
        "cost_vp = {v: {p: "
        "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] + "
        "self.taxi[v].arrival_time for p in self.passenger} for v in self.taxi}\n    "
        "cost = gb.quicksum(self.y[v, p] * cost_vp[v][p] for v in self.taxi for p in "
        "self.passenger)"
    ),
    "nested_dict_loop": (
        "d = {}\n    for v in self.taxi:\n        d[v] = {}\n        for p in "
        "self.passenger:\n            if self.passenger[p].arrTime > 30:\n             "
        "   d[v][p] = self.taxi[v].arrival_time - self.passenger[p].arrTime\n         "
        "   else:\n                d[v][p] = 5\n    cost = gb.quicksum(self.y[v, p] * "
        "d[v][p] for v in self.taxi for p in self.passenger)"
    ),
    "shared_dict_last_wins": (
        "d = {}\n    for v in self.taxi:\n        for p in self.passenger:\n            "
        "d[p] = self.taxi[v].arrival_time\n    cost = gb.quicksum(self.y[v, p] * d[p] "
        "for v in self.taxi for p in self.passenger)"
    ),
    "dict_fixed_key_per_iter": (
        "cost = 0\n    for v in self.taxi:\n        info = {}\n        info['t'] = "
        "self.taxi[v].arrival_time\n        for p in self.passenger:\n            cost "
        "+= self.y[v, p] * info['t']"
    ),
    "dict_after_loop": (
        "for v in self.taxi:\n        info = {'t': self.taxi[v].arrival_time}\n    "
        "cost = gb.quicksum(self.y[v, p] * info['t'] for v in self.taxi for p in "
        "self.passenger)"
    ),
    "per_iter_list": (
        "cost = 0\n    for v in self.taxi:\n        terms = []\n        for p in "
        "self.passenger:\n            if self.passenger[p].arrTime > 20:\n             "
        "   terms.append(self.y[v, p] * self.taxi[v].arrival_time)\n        cost += "
        "gb.quicksum(terms) + len(terms) * 0\n    cost = cost + 0"
    ),
    "per_iter_list_sum": (
        "cost = 0\n    for v in self.taxi:\n        terms = [self.y[v, p] * 2 for p in "
        "self.passenger]\n        terms.append(self.y[v, 150] * 3)\n        cost += "
        "gb.quicksum(terms)"
    ),
    "cumulative_list": (
        "cost = 0\n    terms = []\n    for v in self.taxi:\n        "
        "terms.append(self.y[v, 150])\n        cost += gb.quicksum(terms)"
    ),
    "list_after_loop": (
        "for v in self.taxi:\n        terms = [self.y[v, p] for p in self.passenger]\n "
        "   cost = gb.quicksum(terms)"
    ),
    "named_dicts": (
        "c1 = gb.quicksum(self.y[v, p] * self.passenger[p].arrTime for v in "
        "self.taxi for p in self.passenger)\n    c2 = "
        "gb.quicksum(gb.quicksum(self.y[v, p] for p in self.passenger) ** 2 for v in "
        "self.taxi)\n    costs = {'wait': c1, 'load': c2}\n    weights = {'wait': 0.5, "
        "'load': 100}\n    cost = sum(weights[k] * costs[k] for k in costs)"
    ),
    "regret": (
        "nearest = {p: "
        "min(self.distMatrix[self.taxi[w].start_pos][self.passenger[p].origin] for w "
        "in self.taxi) for p in self.passenger}\n    cost = gb.quicksum(self.y[v, p] "
        "* (self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] - "
        "nearest[p]) for v in self.taxi for p in self.passenger)"
    ),
    "regret_inline": (
        "cost = gb.quicksum(self.y[v, p] * "
        "(self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] - "
        "min(self.distMatrix[self.taxi[w].start_pos][self.passenger[p].origin] for w "
        "in self.taxi)) for v in self.taxi for p in self.passenger)"
    ),
    "tuple_dist": (
        "cost = gb.quicksum(self.y[v, p] * self.distMatrix[self.taxi[v].start_pos, "
        "self.passenger[p].origin] for v in self.taxi for p in self.passenger)"
    ),
    "len_filtered": (
        "n_late = len([p for p in self.passenger if self.passenger[p].arrTime > "
        "100])\n    cost = (1 + n_late) * gb.quicksum(self.y[v, p] for v in self.taxi "
        "for p in self.passenger)"
    ),
    "avg_param": (
        "avg = sum(self.taxi[v].arrival_time for v in self.taxi) / len(self.taxi)\n   "
        " cost = gb.quicksum(self.y[v, p] * max(self.taxi[v].arrival_time - avg, 0) "
        "for v in self.taxi for p in self.passenger)"
    ),
    "weights_index_range": (
        "costs = [gb.quicksum(self.y[v, p] for v in self.taxi for p in "
        "self.passenger), gb.quicksum(self.y[v, p] * self.taxi[v].arrival_time for v "
        "in self.taxi for p in self.passenger)]\n    weights = [2, 3]\n    cost = "
        "gb.quicksum(weights[k] * costs[k] for k in range(len(costs)))"
    ),
    "loop_over_values_dict": (
        "t_free = {v: self.taxi[v].arrival_time for v in self.taxi}\n    latest = "
        "max(t_free.values())\n    cost = gb.quicksum(self.y[v, p] * (latest - "
        "t_free[v]) for v in self.taxi for p in self.passenger)"
    ),
    "tuple_dict_items": (
        "c = {(v, p): "
        "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin] for v in "
        "self.taxi for p in self.passenger if self.passenger[p].arrTime > 20}\n    "
        "cost = gb.quicksum(self.y[v, p] * w for (v, p), w in c.items()) + len(c)"
    ),
    "tuple_dict_values": (
        "c = {}\n    for v in self.taxi:\n        for p in self.passenger:\n            "
        "c[v, p] = self.taxi[v].arrival_time - self.passenger[p].arrTime\n    cost = "
        "sum(c.values()) * gb.quicksum(self.y[v, p] for (v, p) in c.keys())"
    ),
    "enumerate_dict_items": (
        "c = {(v, p): 1 for v in self.taxi for p in self.passenger}\n    cost = 0\n    "
        "for i, (v, p) in enumerate(c):\n        cost += i * self.y[v, p]"
    ),
    "late_binding": (
        "w = 2\n    g = (self.y[v, p] * w for v in self.taxi for p in "
        "self.passenger)\n    w = 5\n    cost = gb.quicksum(g)"
    ),
    "gen_stored_ok": (
        "w = 2\n    g = (self.y[v, p] * w for v in self.taxi for p in "
        "self.passenger)\n    cost = gb.quicksum(g)"
    ),
}


def _renumbered(ctx: ObjectiveContext) -> ObjectiveContext:
    """The same step with passenger ids 150, 151, ... (snippets name passenger 150)."""
    return ObjectiveContext.build(
        [(t.id, t.start_pos, t.arrival_time) for t in ctx.taxis],
        [(150 + k, p.origin, p.destination, p.arrTime) for k, p in enumerate(ctx.passengers)],
        [[ctx.distMatrix[o][d] for d in ctx.distMatrix] for o in ctx.distMatrix],
        list(ctx.distMatrix),
        M=ctx.M,
    )


@pytest.mark.parametrize("name", sorted(TRICKY))
def test_tricky_snippets_agree_with_the_interpreter(name: str) -> None:
    program = parse_code(_objective(TRICKY[name]))
    for k in range(6):
        rng = random.Random(k)
        ctx = _renumbered(random_context(rng))
        try:
            program.value(ctx.with_y(dict.fromkeys(ctx.pairs, 0.0)))
            refused = False
        except ObjectiveCodeError:
            refused = True
        try:
            assert_matches(program, ctx, rng)
        except NotVectorizable:
            continue
        assert not refused, "vectorised a program the interpreter refuses"


# ------------------------------------------------------------------------------------------------
# random programs in the paper's format

LEAVES = (
    "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].origin]",
    "self.distMatrix[self.passenger[p].origin][self.passenger[p].destination]",
    "self.distMatrix[self.taxi[v].start_pos][self.passenger[p].destination]",
    "self.taxi[v].arrival_time",
    "self.passenger[p].arrTime",
    "self.M / 1000",
    "self.taxi[v].index",
    "self.passenger[p].index",
)
TAXIS = ("self.taxi.keys()", "self.taxi", "taxis")
PASSENGERS = ("self.passenger.keys()", "self.passenger", "passengers")


def _param(rng: random.Random, depth: int = 0) -> str:
    if depth >= 2 or rng.random() < 0.3:
        return rng.choice(LEAVES) if rng.random() < 0.85 else str(rng.randint(0, 9))
    a, b = _param(rng, depth + 1), _param(rng, depth + 1)
    forms = (
        f"({a} + {b})",
        f"({a} - {b})",
        f"({a} * 0.5)",
        f"max({a} - {b}, 0)",
        f"min({a}, {b})",
        f"abs({a} - {b})",
        f"({a} if {b} > {_param(rng, 2)} else {_param(rng, 2)})",
        f"({a} / (1 + abs({b})))",
        f"gb.max_({a}, {b})",
        f"(1 if {a} >= {b} else 0)",
    )
    return rng.choice(forms)


def _component(rng: random.Random, k: int) -> tuple[str, str]:
    """(statements, expression) of one cost."""
    tk, pk = rng.choice(TAXIS), rng.choice(PASSENGERS)
    e = _param(rng)
    cond = f" if {_param(rng, 1)} > {_param(rng, 1)}" if rng.random() < 0.3 else ""
    load = f"gb.quicksum(self.y[v, p] for p in {pk})"
    kind = rng.randrange(17)
    if kind <= 1:
        return "", f"gb.quicksum(self.y[v, p] * {e} for v in {tk} for p in {pk}{cond})"
    if kind == 2:
        body = (
            f"    c{k} = 0\n    for v in {tk}:\n        for p in {pk}:\n"
            f"            t = {e}\n            if {_param(rng, 1)} > {_param(rng, 1)}:\n"
            f"                c{k} += t * self.y[v, p]\n            else:\n"
            f"                c{k} -= 0.5 * self.y[v, p]\n"
        )
        return body, f"c{k}"
    if kind == 3:
        spelling = rng.choice([f"{load} ** 2", f"{load} * {load}", f"({load} - 1) ** 2"])
        return "", f"gb.quicksum({spelling} for v in {tk})"
    if kind == 4:
        body = f"    c{k} = 0\n    for v in {tk}:\n        n = {load}\n        c{k} += n * n\n"
        return body, f"c{k}"
    if kind == 5:
        return "", (
            f"gb.quicksum(self.y[v, p] * self.y[v, q] for v in {tk} for p in {pk} "
            f"for q in {pk}{' if p < q' if rng.random() < 0.5 else ''})"
        )
    if kind == 6:
        return "", f"gb.quicksum(gb.max_({load} - {rng.randint(0, 2)}, 0) for v in {tk})"
    if kind == 7:
        body = (
            f"    d{k} = {{}}\n    for v in {tk}:\n        for p in {pk}:\n"
            f"            d{k}[v, p] = {e}\n"
        )
        return body, f"gb.quicksum(self.y[v, p] * d{k}[v, p] for v in {tk} for p in {pk})"
    if kind == 8:
        body = (
            f"    l{k} = []\n    for v in {tk}:\n        for p in {pk}:\n"
            f"            l{k}.append(self.y[v, p] * {e})\n"
        )
        return body, f"gb.quicksum(l{k})"
    if kind == 9:
        body = f"    a{k} = {{v: self.taxi[v].arrival_time for v in {tk}}}\n"
        return body, (
            f"gb.quicksum(self.y[v, p] * max(a{k}[v] + {LEAVES[0]} - self.passenger[p].arrTime, 0)"
            f" for v in {tk} for p in {pk})"
        )
    if kind == 10:
        chain = LEAVES[1].replace("[p].destination", "[q].destination")
        return "", (
            f"gb.quicksum(self.y[v, p] * self.y[v, q] * {chain}"
            f" for v in {tk} for p in {pk} for q in {pk} if p != q)"
        )
    if kind == 11:
        body = (
            f"    tl{k} = list(self.taxi.keys())\n    c{k} = 0\n"
            f"    for i in range(len(tl{k})):\n        v = tl{k}[i]\n"
            f"        for j, p in enumerate({pk}):\n"
            f"            c{k} += (j + 1) * self.y[v, p] * {e}\n"
        )
        return body, f"c{k}"
    if kind == 12:
        body = (
            f"    c{k} = 0\n    for v, tx in self.taxi.items():\n"
            f"        for p, ps in self.passenger.items():\n"
            f"            if tx.arrival_time > ps.arrTime + {rng.randint(0, 200)}:\n"
            f"                continue\n"
            f"            c{k} = c{k} + self.y[v, p] * {e}\n"
        )
        return body, f"c{k}"
    if kind == 13:
        return "", (
            f"gb.quicksum((self.y[v, p] * {e} if {_param(rng, 1)} > {_param(rng, 1)} else "
            f"-self.y[v, p]) for v in {tk} for p in {pk})"
        )
    if kind == 14:
        body = (
            f"    c{k} = 0\n    for v in {tk}:\n        for p in {pk}:\n"
            f"            w = {e}\n            if w <= 10:\n                pen = 0\n"
            f"            elif w < 200:\n                pen = w\n            else:\n"
            f"                pen = 200 + 3 * (w - 200)\n            c{k} += pen * self.y[v, p]\n"
        )
        return body, f"c{k}"
    if kind == 15:
        body = (
            f"    n{k} = {{v: {{p: {e} for p in {pk}}} for v in {tk}}}\n"
            if rng.random() < 0.5
            else f"    n{k} = {{}}\n    for v in {tk}:\n        n{k}[v] = {{}}\n"
            f"        for p in {pk}:\n            n{k}[v][p] = {e}\n"
        )
        return body, f"gb.quicksum(self.y[v, p] * n{k}[v][p] for v in {tk} for p in {pk})"
    return "", f"sum(self.y[v, p] * {e} for v in {tk} for p in {pk}{cond})"


def random_program(seed: int) -> str:
    rng = random.Random(seed)
    lines = ["def dynamic_obj_func(self):"]
    if rng.random() < 0.5:
        lines.append(
            "    taxis = list(self.taxi.keys())\n    passengers = list(self.passenger.keys())"
        )
    else:
        lines.append("    taxis = self.taxi.keys()\n    passengers = self.passenger.keys()")
    names = []
    for k in range(rng.randint(1, 4)):
        body, expr = _component(rng, k)
        if body:
            lines.append(body.rstrip("\n"))
        lines.append(f"    cost{k} = {expr}")
        names.append(f"cost{k}")
    weights = [rng.choice([1, 0.5, 2, 10, 100, -3]) for _ in names]
    if rng.random() < 0.7:
        lines.append(f"    costs = [{', '.join(names)}]\n    weights = {weights}")
        lines.append("    objective = sum(w * c for w, c in zip(weights, costs))")
    else:
        lines.append(
            "    objective = "
            + " + ".join(f"{w} * {n}" for w, n in zip(weights, names, strict=True))
        )
    sense = "MAXIMIZE" if rng.random() < 0.2 else "MINIMIZE"
    lines.append(f"    self.model.setObjective(objective, gb.GRB.{sense})")
    return "\n".join(lines) + "\n"


@SETTINGS
@given(st.integers(0, 10**9), st.integers(0, 10**9))
def test_random_programs(program_seed: int, context_seed: int) -> None:
    program = parse_code(random_program(program_seed))
    rng = random.Random(context_seed)
    ctx = random_context(rng)
    try:
        vectorize(program, ctx)
    except NotVectorizable as exc:
        pytest.fail(f"not vectorised: {exc.reason}\n{program.code}")
    assert_matches(program, ctx, rng)


# ------------------------------------------------------------------------------------------------
# step arrays


def test_step_arrays_from_problem_equal_context() -> None:
    from modevolve.dispatch.problem import AssignmentProblem

    r = np.random.default_rng(0)
    nz = 6
    tt = r.integers(0, 500, (nz, nz)).astype(float)
    np.fill_diagonal(tt, 0)
    problem = AssignmentProblem(
        taxi_ids=np.array([3, 1, 9, 4]),
        start=r.integers(0, nz, 4),
        available=r.integers(0, 300, 4),
        passenger_ids=np.array([11, 17, 12]),
        origin=r.integers(0, nz, 3),
        destination=r.integers(0, nz, 3),
        request=r.integers(0, 300, 3),
        tt=tt,
        zone_ids=(5, 8, 13, 21, 34, 55),
    )
    ctx = ObjectiveContext.from_problem(problem)
    for path in CORPUS[:12]:
        program = parse_answer(path.read_text(encoding="utf-8"))
        a = vectorize(program, StepArrays.from_problem(problem))
        b = vectorize(program, ctx)
        assert np.allclose(a.linear, b.linear) and a.constant == pytest.approx(b.constant)
        assert_matches(program, ctx, random.Random(path.name))
        assert np.allclose(vectorize(program, problem).linear, b.linear)
    assert isinstance(problem, StepProblem) and not isinstance(ctx, StepProblem)
    with pytest.raises(TypeError, match="vectorize needs a step, not dict"):
        vectorize(program, {"tt": tt, "taxi_ids": problem.taxi_ids})


def city_step(nv: int = 2000, npas: int = 600, nz: int = 260) -> StepArrays:
    r = np.random.default_rng(7)
    zones = np.arange(1, nz + 1) * 3
    tt = r.integers(60, 2400, (nz, nz)).astype(float)
    np.fill_diagonal(tt, 0)
    return StepArrays(
        np.arange(nv) + 1000,
        zones[r.integers(0, nz, nv)],
        r.integers(0, 600, nv).astype(float),
        np.arange(npas) + 5000,
        zones[r.integers(0, nz, npas)],
        zones[r.integers(0, nz, npas)],
        r.integers(0, 300, npas).astype(float),
        zones,
        tt,
    )


def test_city_scale_default_objective() -> None:
    program = parse_answer((DATA / "objectives" / "default_blueprint.json").read_text())
    step = city_step()
    canon = vectorize(program, step)
    assert canon.linear.shape == (2000, 600) and canon.is_separable
    assert canon.is_uniform_square == pytest.approx(100.0)
    pickup = step.tt[np.searchsorted(step.zone_ids, step.taxi_start)][
        :, np.searchsorted(step.zone_ids, step.passenger_origin)
    ]
    assert np.all(canon.linear >= pickup - 1e-9)


def test_city_scale_chaining_is_refused_quickly() -> None:
    """Chain products over every pair of passengers beyond MAX_PAIRS are refused outright (the
    scalar interpreter would only spend longer reaching the same cap)."""
    from modevolve.objective_code.canonical import CanonicalTooLarge

    program = parse_answer(
        (DATA / "objectives" / "sequential_chaining_python_fence.txt").read_text()
    )
    with pytest.raises(CanonicalTooLarge, match="pairs of assignment variables"):
        vectorize(program, city_step())


@pytest.mark.parametrize("city", ["nyc", "chicago"])
def test_real_city_step(city: str) -> None:
    from modevolve.scenarios import make_scenario

    ctx = ObjectiveContext.from_scenario(make_scenario(city, 400, 12, 3600, seed=3), before=200)
    rng = random.Random(city)
    for path in CORPUS + PAPER:
        assert_matches(parse_answer(path.read_text(encoding="utf-8")), ctx, rng, n=1)
