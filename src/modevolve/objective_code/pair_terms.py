"""The cost terms `chain_proof` reads, compiled once and evaluated on each step's arrays.

A proven program's linear part is a weighted sum of terms `sum_{v,p} y[v, p] * coef(v, p)`
whose `coef` reads only `self.taxi[v].start_pos` / `.arrival_time`, `self.passenger[p].origin`
/ `.destination` / `.arrTime`, `self.distMatrix[zone][zone]` and literals, through + - * /
(by a literal), ** 0..3, comparisons as 0/1, `a if c else b`, max, min and abs
(`objective_code.chain_proof`). The prover records the linear part, each `coef` and the
weights and sums around them in the program's own order, as a small expression tree (`Term`:
nested tuples); `linear_rows` evaluates it over a step's taxis x passengers with one numpy
operation per node, without walking the syntax tree again (the vectorising compiler's walk is
most of a code objective's step on a city day: issue 23).

The rows are the compiler's only where every value is exact (the zone tables,
`ChainProof.zone_tables_on`: sums in any order are the same numbers); `dispatch.assignment`
uses them once they have matched the compiler bit for bit on a step of the same objective.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from modevolve.objective_code.vectorize_values import MAX_ELEMENTS

#: A coefficient's expression tree: ("lit", x), ("taxi", field), ("passenger", field),
#: ("dist", a, b), ("add" | "mul", a, b), ("neg" | "abs" | "not", a), ("div", a, x),
#: ("pow", a, n), ("max" | "min", (a, ...)), ("cmp", op, a, b), ("if", test, a, b).
Term = tuple[Any, ...]

#: The linear part of an objective without one.
NO_LINEAR: Term = ("lit", 0.0)
ONE: Term = ("lit", 1.0)

#: The comparisons a term may hold, by `ast` class name.
COMPARE = {"Gt": np.greater, "GtE": np.greater_equal, "Lt": np.less, "LtE": np.less_equal,
           "Eq": np.equal, "NotEq": np.not_equal}  # fmt: skip


def term(kind: str, *parts: Any) -> Term | None:
    """The term (kind, *parts), or None where a part (or an argument of max/min) is unknown."""
    for part in parts:
        if part is None or (type(part) is tuple and kind in ("max", "min") and None in part):
            return None
    return (kind, *parts)


def linear_rows(
    linear: Term | None,
    start: np.ndarray,
    available: np.ndarray,
    origin: np.ndarray,
    destination: np.ndarray,
    request: np.ndarray,
    tt: np.ndarray,
) -> np.ndarray | None:
    """The linear part's coefficient over taxis (rows: `start`, `available`) x passengers
    (columns: `origin`, `destination`, `request`), float64; None where the term is unknown,
    the step is larger than the compiler takes, or a value is not finite (the compiler then
    decides)."""
    nv, npas = start.size, origin.size
    if linear is None or nv * npas > MAX_ELEMENTS:
        return None
    fields = {
        ("taxi", "start_pos"): start.astype(np.int64)[:, None],
        ("taxi", "arrival_time"): available.astype(np.float64)[:, None],
        ("passenger", "origin"): origin.astype(np.int64)[None, :],
        ("passenger", "destination"): destination.astype(np.int64)[None, :],
        ("passenger", "arrTime"): request.astype(np.float64)[None, :],
    }
    with np.errstate(all="ignore"):
        value = _Evaluator(fields, np.asarray(tt)).num(linear)
    rows = np.array(np.broadcast_to(value, (nv, npas)), dtype=np.float64)
    return rows if bool(np.isfinite(rows).all()) else None


class _Evaluator:
    """One step's fields; each distinct travel-time lookup is gathered once (`memo`)."""

    def __init__(self, fields: dict[tuple[str, str], np.ndarray], tt: np.ndarray) -> None:
        self.fields = fields
        self.tt = tt
        self.memo: dict[Term, Any] = {}

    def value(self, t: Term) -> Any:
        """The term over the step: a float64 array broadcastable to taxis x passengers, or a
        float (zone fields stay int64 indices, read only by `dist`)."""
        if t[0] != "dist":
            return self._value(t)
        got = self.memo.get(t)
        if got is None:
            got = self.memo[t] = self._value(t)
        return got

    def _value(self, t: Term) -> Any:
        kind = t[0]
        if kind == "lit":
            return float(t[1])
        if kind in ("taxi", "passenger"):
            return self.fields[(kind, t[1])]
        if kind == "dist":
            return self.tt[self.value(t[1]), self.value(t[2])].astype(np.float64)
        if kind == "add":
            return np.add(self.num(t[1]), self.num(t[2]))
        if kind == "mul":
            if t[1] == ONE:  # 1.0 * x is x, bit for bit
                return self.num(t[2])
            return np.multiply(self.num(t[1]), self.num(t[2]))
        if kind == "neg":
            return np.negative(self.num(t[1]))
        if kind == "abs":
            return np.abs(self.num(t[1]))
        if kind == "not":
            return np.subtract(1.0, self.num(t[1]))
        if kind == "div":
            return np.divide(self.num(t[1]), float(t[2]))
        if kind == "pow":
            return np.power(self.num(t[1]), float(t[2]))
        if kind in ("max", "min"):
            f = np.maximum if kind == "max" else np.minimum
            out = self.num(t[1][0])
            for arg in t[1][1:]:
                out = f(out, self.num(arg))
            return out
        if kind == "cmp":
            return COMPARE[t[1]](self.num(t[2]), self.num(t[3])).astype(np.float64)
        if kind == "if":
            return np.where(self.num(t[1]) != 0, self.num(t[2]), self.num(t[3]))
        raise ValueError(f"unknown term {kind!r}")

    def num(self, t: Term) -> Any:
        v = self.value(t)
        return v.astype(np.float64) if type(v) is np.ndarray and v.dtype.kind in "iub" else v
