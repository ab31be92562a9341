"""Expression IR: operator semantics, errors written for an LLM, evaluate, describe."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from modevolve.errors import ModevolveError
from modevolve.solvers import (
    LinExpr,
    Model,
    NonlinearExpressionError,
    abs_,
    describe,
    evaluate,
    max_,
    min_,
    quicksum,
)
from modevolve.solvers import expr as ex


@pytest.fixture
def m() -> Model:
    return Model()


def _vars(m: Model, n: int, binary: bool = True) -> list:
    if binary:
        return m.vars(m.add_binaries(n))
    return m.vars(m.add_vars(n, lb=-2.0, ub=3.0))


def test_linear_arithmetic_matches_python(m: Model) -> None:
    x, y, z = _vars(m, 3, binary=False)
    e = 2 * x - y / 4 + 3 - (x - 1) * 2 + (-z) + 0.5 * (y + z) - 7
    vals = np.array([0.3, -1.7, 2.9])
    a, b, c = vals
    want = 2 * a - b / 4 + 3 - (a - 1) * 2 - c + 0.5 * (b + c) - 7
    assert evaluate(e, vals) == pytest.approx(want)
    assert isinstance(e, LinExpr)
    idx, cf, const = e.to_arrays()
    got = dict(zip(idx.tolist(), cf.tolist(), strict=True))
    assert got == pytest.approx({0: 0.0, 1: 0.25, 2: -0.5})
    assert const == pytest.approx(-2.0)


def test_numpy_scalars_and_reflected_ops(m: Model) -> None:
    x, y = _vars(m, 2)
    e = np.float64(2.0) * x + x * np.int64(3) + np.float32(1.5) - y * np.float64(0.5)
    e = 1 - e
    assert evaluate(e, [1.0, 1.0]) == pytest.approx(1 - (5 + 1.5 - 0.5))
    assert evaluate(10 - x, [1.0, 0.0]) == 9.0


def test_nonlinear_values(m: Model) -> None:
    x, y, z, w = _vars(m, 4)
    e = (
        x * y
        - 2 * (x + y + z) ** 2
        + max_(x - y, z, 0.25)
        + 3 * min_([x, y], constant=0.5)
        - abs_(x - 2 * w)
        + w * max_(y + z - 1, 0)
        + abs(z - 0.5)
    )
    for bits in range(16):
        v = np.array([(bits >> k) & 1 for k in range(4)], dtype=float)
        a, b, c, d = v
        want = (
            a * b
            - 2 * (a + b + c) ** 2
            + max(a - b, c, 0.25)
            + 3 * min(a, b, 0.5)
            - abs(a - 2 * d)
            + d * max(b + c - 1, 0)
            + abs(c - 0.5)
        )
        assert evaluate(e, v) == pytest.approx(want)


def test_binary_powers_and_self_products_simplify(m: Model) -> None:
    x, y = _vars(m, 2)
    assert x**2 is x and x * x is x and x**3 is x
    s = x + y
    assert isinstance(s * s, ex.SquareExpr) and isinstance(s**2, ex.SquareExpr)
    assert s**1 is s and s**0 == 1.0


def test_quicksum_and_sum_are_linear_and_safe(m: Model) -> None:
    n = 20_000
    xs = m.vars(m.add_binaries(n))
    c = np.arange(n, dtype=float) % 7
    q = quicksum(xs[i] * c[i] for i in range(n))
    s = sum(xs[i] * float(c[i]) for i in range(n))  # builtin sum: a lazy chain, no copying
    t = 0
    for i in range(n):
        t += xs[i] * float(c[i])
    v = (np.arange(n) % 3 == 0).astype(float)
    want = float(c @ v)
    for e in (q, s, t):
        assert evaluate(e, v) == pytest.approx(want)
    assert sys.getrecursionlimit() < n  # the flattening above was iterative


def test_shared_subexpressions_do_not_blow_up(m: Model) -> None:
    (x,) = _vars(m, 1)
    t = x + 1
    for _ in range(80):
        t = t + t  # a DAG with 2**80 paths
    assert evaluate(t, [1.0]) == pytest.approx(2.0**81)


def test_expressions_are_immutable(m: Model) -> None:
    x, y, z = _vars(m, 3)
    a = x + y
    b = a + z
    c = a
    c += 5 * z
    a2 = a - y
    assert evaluate(a, [1, 1, 1]) == 2
    assert evaluate(b, [1, 1, 1]) == 3
    assert evaluate(c, [1, 1, 1]) == 7
    assert evaluate(a2, [1, 1, 1]) == 1


def test_quicksum_numbers_and_empty() -> None:
    assert quicksum([]) == 0
    assert quicksum([1, 2, 3]) == 6
    assert quicksum(x for x in [0.5, 0.25]) == 0.75


def test_max_min_abs_numbers_and_call_forms(m: Model) -> None:
    assert max_(1, 5, 3) == 5 and max_([1, 5]) == 5 and max_(2, constant=7) == 7
    assert min_([4, 2], constant=3) == 2 and min_(x for x in [3, 1]) == 1
    assert abs_(-3) == 3 and abs_(2.5) == 2.5
    x, y, z = _vars(m, 3)
    assert max_(x) is x and min_([y]) is y
    nested = max_(max_(x, y), z, constant=0.5)
    assert isinstance(nested, ex.MaxExpr) and len(nested.args) == 3
    assert nested.constant == 0.5
    assert abs_(abs_(x - y)) is abs_(abs_(x - y)).arg or isinstance(abs_(x - y), ex.AbsExpr)
    assert max_(quicksum([]), 2) == 2  # constant expressions behave as numbers
    with pytest.raises(TypeError):
        max_()


def test_constant_expressions_compare_like_numbers() -> None:
    e = LinExpr()
    assert e == 0 and e < 1 and not bool(e) and float(e + 2) == 2.0
    assert LinExpr(3.0) >= 3


@pytest.mark.parametrize(
    ("build", "hint"),
    [
        (lambda x, y, z: bool(x), "gb.max_"),
        (lambda x, y, z: x + 1 if x else 0, "if"),
        (lambda x, y, z: x < y, "gb.max_"),
        (lambda x, y, z: x >= 1, "Comparisons"),
        (lambda x, y, z: x == 1, "Comparisons"),
        (lambda x, y, z: max(x, y), "gb.max_"),
        (lambda x, y, z: sorted([x, y]), "sorted"),
        (lambda x, y, z: x / y, "Divid"),
        (lambda x, y, z: 1 / (x + y), "Divid"),
        (lambda x, y, z: (x + y) // 2, "Divid"),
        (lambda x, y, z: (x + y) ** 3, "** 2"),
        (lambda x, y, z: (x + y) ** 0.5, "** 2"),
        (lambda x, y, z: 2 ** (x + y), "** 2"),
        (lambda x, y, z: z * z, "squared"),
        (lambda x, y, z: z * (z + x), "not built only from binary"),
        (lambda x, y, z: max_(x, y) * abs_(x - y), "not built only from binary"),
        (lambda x, y, z: (x * max_(y, 0)) * z, "not built only from binary"),
        (lambda x, y, z: max_(x, 0) ** 2, "squared"),
        (lambda x, y, z: math.sqrt(x), "float()"),
    ],
)
def test_forbidden_operations_explain_the_fix(m: Model, build, hint: str) -> None:
    x, y = _vars(m, 2)
    z = m.add_var(-1.0, 2.0)
    with pytest.raises(NonlinearExpressionError) as info:
        build(x, y, z)
    assert isinstance(info.value, ModevolveError)
    assert hint in str(info.value)


def test_allowed_higher_degree_binary_products(m: Model) -> None:
    x, y, z = _vars(m, 3)
    c = m.add_var(-1.0, 2.0)
    e = x * y * z + (x + y) * (y * z) + x * max_(c, 0) + (x * y) * c + ((x + y) ** 2) * z
    v = np.array([1.0, 1.0, 0.0, 1.5])
    assert evaluate(e, v) == pytest.approx(0 + 0 + 1.5 + 1.5 + 0)


def test_mixing_models_is_an_error() -> None:
    a, b = Model(), Model()
    (x,) = a.vars(a.add_binaries(1))
    (y,) = b.vars(b.add_binaries(1))
    with pytest.raises(NonlinearExpressionError):
        _ = x + y
    with pytest.raises(NonlinearExpressionError):
        quicksum([x, y])
    with pytest.raises(NonlinearExpressionError):
        b.set_objective(x)


def test_vars_are_hashable_and_cached(m: Model) -> None:
    idx = m.add_binaries(3, name_prefix="y")
    x = m.var(idx[1])
    assert m.var(1) is x and {x: 1}[x] == 1 and x.name == "y[1]"
    assert x.binary and x.lb == 0.0 and x.ub == 1.0
    c = m.add_var(0, 5, name="load")
    assert c.name == "load" and not c.binary and c.ub == 5.0
    with pytest.raises(IndexError):
        m.var(99)


def test_linexpr_constructors(m: Model) -> None:
    x, y = _vars(m, 2)
    assert evaluate(LinExpr([2.0, 3.0], [x, y]), [1, 1]) == 5
    assert evaluate(LinExpr([(2.0, x), (1.0, y)]), [1, 0]) == 2
    assert evaluate(LinExpr(x), [1, 0]) == 1 and LinExpr(4).constant == 4
    with pytest.raises(TypeError):
        LinExpr(x * y)


def test_describe_counts_kinds(m: Model) -> None:
    x, y, z = _vars(m, 3)
    c = m.add_var(0, 4)
    e = 2 * x + y - 3 + x * y + (x + z) ** 2 + x * max_(c, min_(y, z), abs_(x - z)) + max_(x * z, 0)
    d = describe(e)
    assert d.linear_terms == 2 and d.constant == -3.0
    assert d.binary_products == 2 and d.mixed_products == 1 and d.squares == 1
    assert d.max_terms == 2 and d.min_terms == 1 and d.abs_terms == 1
    assert d.as_dict()["squares"] == 1
    assert describe(5).constant == 5.0 and describe(x).linear_terms == 1


def test_nonlinear_expr_accessors(m: Model) -> None:
    x, y = _vars(m, 2)
    p = x * y
    e = 2 * x + 3 * p - p + 1
    assert isinstance(e, ex.NonlinearExpr)
    ((coef, node),) = e.nonlinear_terms  # the same node object merges
    assert coef == 2.0 and isinstance(node, ex.ProductExpr)
    assert e.linear_part.constant == 1.0 and "NonlinearExpr" in repr(e)
