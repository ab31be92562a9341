"""Why an expression has no exact MILP form, in words for its author (often an LLM)."""

from __future__ import annotations

from modevolve.errors import ModevolveError


class NonlinearExpressionError(ModevolveError, ValueError):
    """An expression that cannot be turned into an exact MILP; the message says what to write."""


MSG_BOOL = (
    "An expression with decision variables has no True/False value until the solver runs, so it "
    "cannot be used in `if`, `while`, `and`, `or`, `not` or `bool()`. Branch only on data "
    "(distances, times, capacities), or write the logic arithmetically: gb.max_(expr, 0) for a "
    "positive part, gb.min_(a, b) for the smaller term, gb.abs_(expr) for a magnitude, or multiply "
    "a term by a binary variable such as y[v, p] to switch it on only when that assignment is made."
)
MSG_FLOAT = (
    "An expression with decision variables has no numeric value before the solver runs, so "
    "float(), int(), round() and math.* functions cannot be applied to it. Apply them to data "
    "only, and use gb.max_, gb.min_, gb.abs_ or ** 2 on expressions."
)
MSG_CMP = (
    "Comparisons (<, <=, >, >=, ==, !=) between expressions with decision variables cannot be "
    "evaluated while building the objective, and builtins max(), min() and sorted() compare "
    "their arguments. Use gb.max_(a, b) / gb.min_(a, b) for the larger / smaller of expressions, "
    "gb.max_(a - b, 0) for the amount by which a exceeds b, and compare only numbers (data)."
)
MSG_DIV = (
    "Dividing by an expression with decision variables (or //, %) is not linear. Divide only by "
    "numbers (data), e.g. expr / n_passengers, or multiply by a precomputed weight such as "
    "(1.0 / dist) * y[v, p]."
)
MSG_POW = (
    "Only the powers 0, 1 and 2 of an expression are supported: write expr ** 2 (or expr * expr) "
    "for a square. For other growth use a piecewise term such as gb.max_(expr - threshold, 0), "
    "or a constant weight times the expression."
)
MSG_PRODUCT = (
    "This product multiplies two factors that are not built only from binary variables "
    "(a continuous variable, or a max_/min_/abs_ term, on both sides), which has no exact MILP "
    "form. Multiply such a term only by numbers or by expressions of binary variables such as "
    "y[v, p] (e.g. y[v, p] * gb.max_(t - limit, 0) is fine)."
)
MSG_SQUARE = (
    "Squares are supported only for sums of binary variables such as "
    "(gb.quicksum(y[v, p] for p in P)) ** 2. A continuous variable or a max_/min_/abs_ term cannot "
    "be squared exactly in a MILP; use it linearly, e.g. weight * gb.max_(expr, 0)."
)
