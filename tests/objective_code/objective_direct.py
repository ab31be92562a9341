"""The paper's objectives written directly in Python (for numbers or the solver IR), and helpers.

Each `direct_*` function computes the same objective as the matching answer in
tests/data/objectives/, without the interpreter: `qs` is `sum` for numbers or
`modevolve.solvers.quicksum` for solver variables.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from modevolve.objective_code import ObjectiveContext

DATA = Path(__file__).resolve().parents[1] / "data" / "objectives"
Sum = Callable[[Any], Any]


def _tables(ctx: ObjectiveContext) -> tuple[dict[int, Any], dict[int, Any], Any]:
    return {t.id: t for t in ctx.taxis}, {p.id: p for p in ctx.passengers}, ctx.distMatrix


def direct_default(ctx: ObjectiveContext, y: Mapping[Any, Any], qs: Sum) -> Any:
    T, P, D = _tables(ctx)
    c1 = qs(y[v, p] * D[T[v].start_pos][P[p].origin] for v in T for p in P)
    c2 = qs(y[v, p] * D[T[v].start_pos][P[p].destination] for v in T for p in P)
    c3 = qs(y[v, p] * max(T[v].arrival_time - P[p].arrTime, 0) for v in T for p in P)
    c4 = qs(qs(y[v, p] for p in P) ** 2 for v in T)
    return sum(w * c for w, c in zip([1, 1, 1, 100], [c1, c2, c3, c4], strict=True))


def direct_dynamic(ctx: ObjectiveContext, y: Mapping[Any, Any], qs: Sum) -> Any:
    T, P, D = _tables(ctx)
    c1 = qs(y[v, p] * D[T[v].start_pos][P[p].origin] for v in T for p in P)
    c2: Any = 0
    for v, t in T.items():
        for p, q in P.items():
            scale = 1.0 / (1.0 + max(q.arrTime - t.arrival_time, 0) / 60.0)
            c2 += y[v, p] * D[t.start_pos][q.origin] * scale
    c3 = qs(
        y[v, p] * max(T[v].arrival_time + D[T[v].start_pos][P[p].origin] - P[p].arrTime, 0)
        for v in T
        for p in P
    )
    c4 = qs(qs(y[v, p] for p in P) ** 2 for v in T)
    c5 = qs(
        y[v, p]
        * (
            max(T[v].arrival_time, P[p].arrTime)
            + D[T[v].start_pos][P[p].origin]
            + D[P[p].origin][P[p].destination]
        )
        / ctx.M
        for v in T
        for p in P
    )
    return sum(w * c for w, c in zip([1, 5, 80, 1000, 10], [c1, c2, c3, c4, c5], strict=True))


def direct_quadratic(ctx: ObjectiveContext, y: Mapping[Any, Any], qs: Sum) -> Any:
    T, P, D = _tables(ctx)
    load = len(P) / len(T) if T else 0
    c1 = qs(
        y[v, p] * (D[T[v].start_pos][P[p].origin] + D[P[p].origin][P[p].destination])
        for v in T
        for p in P
    )
    c2 = qs((qs(y[v, p] for p in P) - load) ** 2 for v in T)
    c3: Any = 0
    for v in T:
        for p in P:
            for q in P:
                if p < q:
                    c3 += y[v, p] * y[v, q]
    c4 = qs(y[v, p] * max(T[v].arrival_time - P[p].arrTime, 0) for v in T for p in P)
    return sum(w * c for w, c in zip([1, 500, 50, 1], [c1, c2, c3, c4], strict=True))


def direct_busy(ctx: ObjectiveContext, y: Mapping[Any, Any], qs: Sum) -> Any:
    T, P, D = _tables(ctx)
    c1 = qs(y[v, p] * D[T[v].start_pos][P[p].origin] for v in T for p in P)
    c2 = qs(
        y[v, p] * (D[T[v].start_pos][P[p].origin] + D[P[p].origin][P[p].destination])
        for v in T
        for p in P
    )
    c3 = qs(qs(y[v, p] for p in P) ** 2 for v in T)
    c4 = qs(y[v, p] * (1 if T[v].arrival_time > P[p].arrTime else 0) for v in T for p in P)
    return sum(w * c for w, c in zip([1, 0.5, 100, 300], [c1, c2, c3, c4], strict=True))


def direct_sequential(ctx: ObjectiveContext, y: Mapping[Any, Any], qs: Sum) -> Any:
    T, P, D = _tables(ctx)
    c1 = qs(
        y[v, p] * max(T[v].arrival_time + D[T[v].start_pos][P[p].origin] - P[p].arrTime, 0)
        for v in T
        for p in P
    )
    c2 = qs(y[v, p] * D[T[v].start_pos][P[p].origin] for v in T for p in P)
    c3 = qs(
        y[v, p] * y[v, q] * D[P[p].destination][P[q].origin]
        for v in T
        for p in P
        for q in P
        if p != q
    )
    c4 = qs(qs(y[v, p] for p in P) ** 2 for v in T)
    c5 = qs(
        y[v, p] * max(P[p].arrTime - T[v].arrival_time - D[T[v].start_pos][P[p].origin], 0)
        for v in T
        for p in P
    )
    return sum(w * c for w, c in zip([10, 1, 0.5, 100, 2], [c1, c2, c3, c4, c5], strict=True))


#: Answer file -> the direct objective it must equal.
ANSWERS: dict[str, Callable[..., Any]] = {
    "default_blueprint.json": direct_default,
    "default_bare_def_prose.txt": direct_default,
    "dynamic_penalties_think_fenced.txt": direct_dynamic,
    "dynamic_penalties_unclosed_think.txt": direct_dynamic,
    "quadratic_load_balance_prose_indented.txt": direct_quadratic,
    "quadratic_double_escaped.txt": direct_quadratic,
    "busy_taxi_close_think_bad_escapes.txt": direct_busy,
    "busy_taxi_python_dict.txt": direct_busy,
    "busy_taxi_mixed_tabs.txt": direct_busy,
    "sequential_chaining_python_fence.txt": direct_sequential,
    "sequential_chaining_json_compact.txt": direct_sequential,
}


def tiny_context() -> ObjectiveContext:
    """3 taxis x 3 passengers on 4 zones; taxi 2 is busy past two requests."""
    zones = [11, 12, 13, 14]
    matrix = [[0, 120, 250, 310], [130, 0, 140, 260], [240, 150, 0, 90], [300, 270, 100, 0]]
    taxis = [(1, 11, 0), (2, 13, 200), (3, 14, 20)]
    passengers = [(7, 12, 14, 30), (8, 11, 13, 150), (9, 14, 12, 260)]
    return ObjectiveContext.build(taxis, passengers, matrix, zones, M=100_000)


def medium_context() -> ObjectiveContext:
    """6 taxis x 7 passengers, fractional times, for random-assignment comparisons."""
    zones = [1, 2, 3, 4, 5]
    matrix = [
        [0 if i == j else 35 * abs(i - j) + 11 * ((i + 2 * j) % 3) for j in range(5)]
        for i in range(5)
    ]
    taxis = [(100 + k, zones[k % 5], 37.5 * k) for k in range(6)]
    passengers = [(200 + k, zones[(3 * k) % 5], zones[(k + 1) % 5], 41.25 * k) for k in range(7)]
    return ObjectiveContext.build(taxis, passengers, matrix, zones, M=100_000)


def answer_text(name: str) -> str:
    return (DATA / name).read_text(encoding="utf-8")
