"""Exactness of compile(): MILP optimum == brute-force optimum over all binary assignments."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from modevolve.solvers import Model, SolveStatus, abs_, evaluate, max_, min_, quicksum
from modevolve.solvers.highs import HighsBackend

N = 5  # binaries per random model: 32 assignments
COEF = st.sampled_from([-3, -2, -1, -0.5, 0.5, 1, 2, 3])
CONST = st.sampled_from([-2, -1, 0, 0.5, 1, 2])
IDX = st.integers(0, N - 1)
LIN = st.tuples(st.just("lin"), st.lists(st.tuples(COEF, IDX), min_size=1, max_size=4), CONST)
BP = st.one_of(
    st.tuples(st.just("prod"), LIN, LIN),
    st.tuples(st.just("sq"), LIN),
    st.tuples(st.just("vv"), IDX, IDX),
    st.tuples(st.just("vvv"), IDX, IDX, IDX),
)


# LINC may also use the continuous variable (index N); it never enters a product of two
# non-binary factors (`prod`, `sq` use LIN only), so every generated objective is valid.
LINC = st.tuples(
    st.just("lin"), st.lists(st.tuples(COEF, st.integers(0, N)), min_size=1, max_size=4), CONST
)


def _extend(inner: st.SearchStrategy) -> st.SearchStrategy:
    args = st.lists(inner, min_size=1, max_size=3)
    return st.one_of(
        st.tuples(st.just("max"), args, st.none() | CONST),
        st.tuples(st.just("min"), args, st.none() | CONST),
        st.tuples(st.just("abs"), inner),
        st.tuples(st.just("sum"), COEF, inner, COEF, inner),
        st.tuples(st.just("xtimes"), IDX, inner),
    )


TERM = st.recursive(st.one_of(LIN, BP), _extend, max_leaves=6)
TERM_C = st.recursive(st.one_of(LINC, BP), _extend, max_leaves=6)
OBJECTIVE = st.lists(st.tuples(COEF, TERM), min_size=1, max_size=5)
CONSTRAINT = st.none() | st.tuples(
    st.lists(IDX, min_size=1, max_size=N, unique=True),
    st.sampled_from(["<=", ">=", "=="]),
    st.integers(0, 3),
)


def build(recipe: Any, x: list) -> Any:
    kind = recipe[0]
    if kind == "lin":
        return quicksum(c * x[i] for c, i in recipe[1]) + recipe[2]
    if kind == "prod":
        return build(recipe[1], x) * build(recipe[2], x)
    if kind == "sq":
        return build(recipe[1], x) ** 2
    if kind == "vv":
        return x[recipe[1]] * x[recipe[2]]
    if kind == "vvv":
        return x[recipe[1]] * x[recipe[2]] * x[recipe[3]]
    if kind in ("max", "min"):
        fn = max_ if kind == "max" else min_
        return fn([build(r, x) for r in recipe[1]], constant=recipe[2])
    if kind == "abs":
        return abs_(build(recipe[1], x))
    if kind == "sum":
        return recipe[1] * build(recipe[2], x) + recipe[3] * build(recipe[4], x)
    if kind == "xtimes":
        return x[recipe[1]] * build(recipe[2], x)
    raise AssertionError(kind)


def brute_force(m: Model, obj: Any, feasible: Any, maximize: bool) -> float | None:
    best = None
    for bits in itertools.product((0.0, 1.0), repeat=m.n_vars):
        v = np.array(bits)
        if not feasible(v):
            continue
        val = evaluate(obj, v)
        if best is None or (val > best if maximize else val < best):
            best = val
    return best


def close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-4 + 1e-6 * abs(b)


def check(m: Model, obj: Any, feasible: Any, maximize: bool, lp_first: bool = True) -> None:
    want = brute_force(m, obj, feasible, maximize)
    res = HighsBackend(lp_first=lp_first).solve(m, mip_rel_gap=0.0, threads=1)
    if want is None:
        assert res.status is SolveStatus.INFEASIBLE, res.message
        assert res.values is None and res.objective is None
        return
    assert res.status is SolveStatus.OPTIMAL, res.message
    assert res.values is not None and res.objective is not None
    assert close(res.objective, want), (res.objective, want)
    assert feasible(res.values)
    assert close(evaluate(obj, res.values), want)
    assert close(m.objective_value(res.values), res.objective)


def _model(recipe: Any, constraint: Any, maximize: bool) -> tuple[Model, Any, Any]:
    m = Model()
    x = m.vars(m.add_binaries(N))
    obj = quicksum(c * build(t, x) for c, t in recipe)
    m.set_objective(obj, "max" if maximize else "min")
    if constraint is None:
        return m, obj, lambda v: True
    subset, sense, rhs = constraint
    m.add_constraint(quicksum(x[i] for i in subset), sense, rhs)
    ops = {"<=": np.less_equal, ">=": np.greater_equal, "==": np.equal}
    return m, obj, lambda v: bool(ops[sense](v[subset].sum(), rhs))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(recipe=OBJECTIVE, constraint=CONSTRAINT, maximize=st.booleans())
def test_random_objectives_match_brute_force(recipe: Any, constraint: Any, maximize: bool) -> None:
    m, obj, feasible = _model(recipe, constraint, maximize)
    check(m, obj, feasible, maximize)


@settings(max_examples=40, deadline=None)
@given(recipe=OBJECTIVE, maximize=st.booleans())
def test_random_objectives_without_lp_shortcut(recipe: Any, maximize: bool) -> None:
    m, obj, feasible = _model(recipe, None, maximize)
    check(m, obj, feasible, maximize, lp_first=False)


@settings(max_examples=60, deadline=None)
@given(
    groups=st.lists(
        st.tuples(
            st.lists(st.tuples(st.sampled_from([1, 2, 3, -1, 0.5, 1.5]), IDX), max_size=5),
            st.sampled_from([-3.0, -1.0, -0.5, 0.5, 1.0, 4.0]),
            st.sampled_from([0.0, -1.5, 2.0]),
        ),
        min_size=1,
        max_size=4,
    ),
    linear=st.lists(COEF, min_size=N, max_size=N),
    maximize=st.booleans(),
)
def test_fast_path_squares_match_expression_path(groups: Any, linear: Any, maximize: bool) -> None:
    """add_linear_objective/add_convex_squares == the same objective written as expressions."""
    fast, slow = Model(), Model()
    xf = fast.add_binaries(N)
    xs = slow.vars(slow.add_binaries(N))
    fast.add_linear_objective(xf, linear)
    obj = quicksum(c * v for c, v in zip(linear, xs, strict=True))
    ptr = [0]
    idx: list[int] = []
    cf: list[float] = []
    for terms, w, k0 in groups:
        idx += [i for _, i in terms]
        cf += [c for c, _ in terms]
        ptr.append(len(idx))
        obj = obj + w * (quicksum(c * xs[i] for c, i in terms) + k0) ** 2
    fast.add_convex_squares(ptr, idx, cf, [g[1] for g in groups], [g[2] for g in groups])
    sense = "max" if maximize else "min"
    fast.set_objective(0.0, sense)
    slow.set_objective(obj, sense)
    want = brute_force(slow, obj, lambda v: True, maximize)
    assert want is not None
    for mod in (fast, slow):
        res = HighsBackend().solve(mod, mip_rel_gap=0.0)
        assert res.status is SolveStatus.OPTIMAL
        assert close(res.objective, want)
        assert close(mod.objective_value(res.values), want)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(recipe=st.lists(st.tuples(COEF, TERM_C), min_size=1, max_size=4), maximize=st.booleans())
def test_random_objectives_with_a_continuous_variable(recipe: Any, maximize: bool) -> None:
    """With c in [-2, 3]: the solution's true value equals the reported optimum, and no point of
    a fine grid over c (times all binary assignments) is better."""
    m = Model()
    x = m.vars(m.add_binaries(N))
    x.append(m.add_var(-2.0, 3.0))
    obj = quicksum(k * build(t, x) for k, t in recipe)
    m.set_objective(obj, "max" if maximize else "min")
    res = HighsBackend().solve(m, mip_rel_gap=0.0, threads=1)
    assert res.status is SolveStatus.OPTIMAL, res.message
    assert close(evaluate(obj, res.values), res.objective)
    assert -2.0 - 1e-6 <= res.values[N] <= 3.0 + 1e-6  # HiGHS primal feasibility tolerance
    grid = []
    for bits in itertools.product((0.0, 1.0), repeat=N):
        for cv in np.linspace(-2.0, 3.0, 21):
            grid.append(evaluate(obj, np.array([*bits, cv])))
    best = max(grid) if maximize else min(grid)
    assert (res.objective >= best - 1e-4) if maximize else (res.objective <= best + 1e-4)


def test_mccormick_with_continuous_variable() -> None:
    """y * c for binary y and continuous c in [-2, 3] is exact in both directions."""
    for sense, want in (("min", -2.0 - 1.0), ("max", 3.0 + 0.0)):
        m = Model()
        y, z = m.vars(m.add_binaries(2))
        c = m.add_var(-2.0, 3.0)
        m.add_constraint(c + 2 * z, "<=", 3.0)
        m.set_objective(y * c - z, sense)
        res = HighsBackend().solve(m, mip_rel_gap=0.0)
        assert res.status is SolveStatus.OPTIMAL
        assert res.objective == pytest.approx(want)
        assert m.objective_value(res.values) == pytest.approx(want)


def test_max_of_continuous_in_concave_position() -> None:
    """-max_(c, 1 - c) needs the binary (big-M) form; optimum at c = 0.5 gives -0.5 ... max."""
    m = Model()
    c = m.add_var(0.0, 1.0)
    m.set_objective(-max_(c, 1 - c), "min")  # maximise max(c, 1 - c): c in {0, 1}
    res = HighsBackend().solve(m, mip_rel_gap=0.0)
    assert res.objective == pytest.approx(-1.0)
    m.set_objective(max_(c, 1 - c), "min")  # convex: LP epigraph, c = 0.5
    res = HighsBackend().solve(m, mip_rel_gap=0.0)
    assert res.objective == pytest.approx(0.5)


def test_unbounded_term_in_product_is_reported() -> None:
    from modevolve.solvers import NonlinearExpressionError

    m = Model()
    (y,) = m.vars(m.add_binaries(1))
    c = m.add_var(0.0)  # no upper bound
    m.set_objective(y * c)
    with pytest.raises(NonlinearExpressionError, match="finite bounds"):
        m.compile()


def test_nonlinear_constraints_match_brute_force() -> None:
    m = Model()
    x = m.vars(m.add_binaries(4))
    m.add_constraint(max_(x[0], x[1]) + abs_(x[2] - x[3]), ">=", 2)
    m.add_constraint(min_(x[0], x[2]), "<=", 0)
    m.add_constraint(x[1] * x[3] + (x[0] + x[2]) ** 2, "==", 1)
    obj = quicksum((i + 1) * v for i, v in enumerate(x))

    def feasible(v: np.ndarray) -> bool:
        return (
            max(v[0], v[1]) + abs(v[2] - v[3]) >= 2
            and min(v[0], v[2]) <= 0
            and v[1] * v[3] + (v[0] + v[2]) ** 2 == 1
        )

    for sense in ("min", "max"):
        m.set_objective(obj, sense)
        check(m, obj, feasible, sense == "max")


def test_regression_mip_after_fractional_lp() -> None:
    """HiGHS took the fractional LP point as a MIP start and misreported the objective."""
    recipe = [
        (-3, ("sum", -3, ("vv", 1, 2), 0.5, ("vv", 0, 2))),
        (
            2,
            (
                "xtimes",
                0,
                (
                    "max",
                    [
                        ("lin", [(-3, 0)], -2),
                        ("prod", ("lin", [(-2, 0), (0.5, 0)], 2), ("lin", [(0.5, 1), (2, 0)], 0)),
                    ],
                    None,
                ),
            ),
        ),
    ]
    m, obj, feasible = _model(recipe, None, False)
    check(m, obj, feasible, False)
