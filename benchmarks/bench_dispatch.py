"""Two-level dispatcher speed (by hand: `python benchmarks/bench_dispatch.py`).

Part 1: one full simulation of S1..S9 of both cities with the default objective (paper semantics),
split into level 1, level 2 and the rest (simulator), for the exact linear-assignment path
(`level1=auto`) and the HiGHS MILP (`level1=milp`); the ratio column is milp / auto wall time,
measured in the same run. Part 2: level-1 time as passengers x taxis grow up to 500 x 250, with the
default objective and with a compiled objective-code program (the LLM path).
"""

from __future__ import annotations

import time

import numpy as np

from modevolve.dispatch.assignment import AssignmentSettings, solve_assignment
from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.problem import AssignmentProblem
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
from modevolve.registry import make_planner
from modevolve.scenarios import SUITE, suite_scenario
from modevolve.sim import simulate


def best_of(fn, repeat: int):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def part1() -> None:
    print("city    scen  auto_s  l1_s    l2_s    sim_s   milp_s  milp/auto  wait_min(auto/milp)")
    for city in ("nyc", "chicago"):
        for key in SUITE:
            sc = suite_scenario(city, key)
            ta, ra = best_of(lambda sc=sc: simulate(sc, make_planner(level1="auto")), 3)
            tm, rm = best_of(lambda sc=sc: simulate(sc, make_planner(level1="milp")), 1)
            m = ra.metrics
            sim_s = ta - m["level1_s"] - m["level2_s"]
            waits = f"{ra.mean_wait_min:.2f}/{rm.mean_wait_min:.2f}"
            print(
                f"{city:7} {key:4} {ta:7.3f} {m['level1_s']:7.3f} {m['level2_s']:7.3f} "
                f"{sim_s:7.3f} {tm:7.3f} {tm / ta:9.1f}  {waits}"
            )


def random_problem(npas: int, nv: int, seed: int = 0) -> AssignmentProblem:
    city = suite_scenario("nyc", "S1").city
    rng = np.random.default_rng(seed)
    n = city.n_zones
    return AssignmentProblem(
        taxi_ids=np.arange(nv),
        start=rng.integers(0, n, nv),
        available=rng.integers(0, 900, nv),
        passenger_ids=np.arange(npas),
        origin=rng.integers(0, n, npas),
        destination=rng.integers(0, n, npas),
        request=rng.integers(0, 900, npas),
        tt=city.tt,
        zone_ids=city.zone_ids,
    )


def part2() -> None:
    print("\nlevel 1 by size (default objective: auto, milp; objective code: milp)")
    print("P x C       auto_s   milp_s   code_s   milp/auto")
    code = CodeObjective.from_text(DEFAULT_OBJECTIVE_CODE, "default-code")
    obj = manual_objective("default")
    milp = AssignmentSettings(method="milp")
    for npas, nv in ((50, 25), (100, 50), (100, 200), (200, 100), (300, 150), (500, 250)):
        p = random_problem(npas, nv)
        ta, _ = best_of(lambda p=p: solve_assignment(p, obj, AssignmentSettings()), 2)
        tm, _ = best_of(lambda p=p: solve_assignment(p, obj, milp), 1)
        tc, _ = best_of(lambda p=p: solve_assignment(p, code, milp), 1)
        print(f"{npas:3} x {nv:3}  {ta:8.3f} {tm:8.3f} {tc:8.3f} {tm / ta:10.1f}")


if __name__ == "__main__":
    import sys

    if "--sizes-only" not in sys.argv:
        part1()
    part2()
