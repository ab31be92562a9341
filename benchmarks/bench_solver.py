"""Benchmark of the solver layer on a level-1-sized assignment.

Random 100 passengers x 200 taxis: y[v, p] binary, each passenger exactly one taxi, objective
sum cost[v, p] * y[v, p] + 100 * sum_v (sum_p y[v, p])^2.  Built twice: through the vectorised
fast path (add_rows / add_linear_objective / add_convex_squares) and through the expression path
(quicksum and ** 2, as objective code produces).  Prints build, compile, load and solve times.

    .venv/bin/python benchmarks/bench_solver.py [--passengers 100] [--taxis 200] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from modevolve.solvers import Model, get_backend, quicksum


def build_fast(cost: np.ndarray, weight: float) -> Model:
    n_taxi, n_pass = cost.shape
    m = Model("fast")
    y = m.add_binaries(n_taxi * n_pass).reshape(n_taxi, n_pass)  # y[v, p] = v * P + p
    m.add_rows(np.arange(0, n_taxi * n_pass + 1, n_taxi), y.T.ravel(), 1.0, 1.0, 1.0)
    m.add_linear_objective(y.ravel(), cost.ravel())
    m.add_convex_squares(
        np.arange(0, n_taxi * n_pass + 1, n_pass), y.ravel(), 1.0, np.full(n_taxi, weight)
    )
    return m


def build_expr(cost: np.ndarray, weight: float) -> Model:
    n_taxi, n_pass = cost.shape
    m = Model("expr")
    idx = m.add_binaries(n_taxi * n_pass)
    y = {(v, p): m.var(idx[v * n_pass + p]) for v in range(n_taxi) for p in range(n_pass)}
    c = cost.tolist()
    for p in range(n_pass):
        m.add_constraint(quicksum(y[v, p] for v in range(n_taxi)), "==", 1)
    obj = quicksum(y[v, p] * c[v][p] for v in range(n_taxi) for p in range(n_pass))
    obj += weight * quicksum(quicksum(y[v, p] for p in range(n_pass)) ** 2 for v in range(n_taxi))
    m.set_objective(obj, "min")
    return m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--passengers", type=int, default=100)
    ap.add_argument("--taxis", type=int, default=200)
    ap.add_argument("--weight", type=float, default=100.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    backend = get_backend("highs")
    print(f"{args.passengers} passengers x {args.taxis} taxis, weight {args.weight}")
    print("seconds; 'cpu' is process CPU time (robust to a busy machine), the rest wall time")
    head = ("path", "build", "compile", "load", "solve", "total", "cpu")
    print(f"{head[0]:6}" + "".join(f"{h:>9}" for h in head[1:]) + "  result")
    for rep in range(args.repeat):
        cost = rng.uniform(1.0, 60.0, size=(args.taxis, args.passengers))
        objs = []
        for name, builder in (("fast", build_fast), ("expr", build_expr)):
            c0, t0 = time.process_time(), time.perf_counter()
            m = builder(cost, args.weight)
            t_build = time.perf_counter() - t0
            cm = m.compile()
            res = backend.solve(cm, threads=args.threads, mip_rel_gap=1e-6)
            cpu = time.process_time() - c0
            load = res.build_s - cm.compile_s
            total = t_build + cm.compile_s + res.wall_s
            objs.append(res.objective)
            nums = (t_build, cm.compile_s, load, res.solve_s, total, cpu)
            print(
                f"{name:6}" + "".join(f"{v:9.3f}" for v in nums) + f"  {res.status.value} "
                f"obj={res.objective:.4f} cols={res.n_vars} rows={res.n_rows} nodes={res.nodes}"
            )
        if objs[0] is not None and objs[1] is not None and abs(objs[0] - objs[1]) > 1e-6:
            print(f"  WARNING: paths disagree on repeat {rep}: {objs}")


if __name__ == "__main__":
    main()
