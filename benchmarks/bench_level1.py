"""Level-1 compile and solve speed of objective code against the built-in default (by hand).

    .venv/bin/python benchmarks/bench_level1.py [--quick]

Every ratio is against the built-in default objective simulated in the same run (best of
`--repeat` whole simulations, paper semantics):

1. The manual objectives written as objective code (`MANUAL_OBJECTIVE_CODE`) vs the built-in
   of the same name on S6 and S9 of both cities (target: ratio <= 1.2, same total wait).
2. The corpus of LLM-style objectives in `tests/data/level1_corpus/` on S6 and S9 of both
   cities: per-simulation time / default (target: median <= 1.5, max <= 5), fallbacks and
   limited steps (target 0), the routes taken and how many steps the vectorised compiler took.
3. Scale (NYC, seed 1): P400_C200_T1200, P2000_C1000_T3600, P6000_C2000_T3600 with the
   default and an offline-evolved objective (`benchmarks/data/offline_best_nyc_s9.txt`; target
   code <= 2x default at every size, default per request at P6000 <= 3x its P2000 cost).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections import Counter
from pathlib import Path

from modevolve.dispatch.code_objective import CodeObjective
from modevolve.dispatch.objectives import MANUAL_OBJECTIVE_CODE, manual_objective
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.scenarios import resolve_scenario
from modevolve.sim import simulate

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "data" / "level1_corpus"
EVOLVED = ROOT / "benchmarks" / "data" / "offline_best_nyc_s9.txt"
CELLS = [("nyc", "S6"), ("nyc", "S9"), ("chicago", "S6"), ("chicago", "S9")]


class Counting(CodeObjective):
    """A code objective that counts which compiler built each step."""

    def __init__(self, text: str, name: str) -> None:
        other = CodeObjective.from_text(text, name)
        super().__init__(other.program, name)
        self.compilers: Counter[str] = Counter()

    def canonical(self, problem):
        canon = super().canonical(problem)
        self.compilers[self.last_compile[0]] += 1
        return canon


def timed(scenario, objective, repeat: int):
    best, res = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate(scenario, TwoLevelDispatcher(objective))
        best = min(best, time.perf_counter() - t0)
    return best, res


def part1(repeat: int) -> None:
    print("1. manual objectives as code vs built-in (whole simulation, best of", repeat, ")")
    print(f"{'cell':12} {'objective':22} {'builtin_s':>9} {'code_s':>8} {'ratio':>6}  same")
    ratios = []
    for city, key in CELLS:
        sc = resolve_scenario(city, key)
        for name, text in MANUAL_OBJECTIVE_CODE.items():
            tb, rb = timed(sc, manual_objective(name), repeat)
            tc, rc = timed(sc, CodeObjective.from_text(text, name), repeat)
            same = rb.metrics["total_wait_s"] == rc.metrics["total_wait_s"]
            ratios.append(tc / tb)
            print(f"{city + ' ' + key:12} {name:22} {tb:9.4f} {tc:8.4f} {tc / tb:6.2f}  {same}")
    print(f"   max ratio {max(ratios):.2f} (target <= 1.2)\n")


def part2(repeat: int, files: list[Path]) -> None:
    print(f"2. corpus of {len(files)} objectives (tests/data/level1_corpus) vs default")
    ratios: list[float] = []
    fallbacks = limited = 0
    routes: Counter[str] = Counter()
    compilers: Counter[str] = Counter()
    slowest: list[tuple[float, str]] = []
    for city, key in CELLS:
        sc = resolve_scenario(city, key)
        t_default, _ = timed(sc, manual_objective("default"), repeat)
        for f in files:
            obj = Counting(f.read_text(encoding="utf-8"), f.stem)
            t, res = timed(sc, obj, repeat)
            ratios.append(t / t_default)
            slowest.append((t / t_default, f"{city} {key} {f.stem}"))
            fallbacks += int(res.metrics.get("fallbacks", 0))
            limited += int(res.metrics.get("level1_limited_steps", 0))
            routes.update(res.metrics.get("level1_routes", {}))
            compilers.update(obj.compilers)
        print(f"   {city} {key}: default {t_default:.4f} s")
    print(
        f"   time / default: median {statistics.median(ratios):.2f} (target <= 1.5), "
        f"max {max(ratios):.2f} (target <= 5)"
    )
    print(f"   fallbacks {fallbacks}, limited steps {limited} (targets 0)")
    print(f"   routes {dict(routes)}; compilers {dict(compilers)}")
    for r, what in sorted(slowest, reverse=True)[:5]:
        print(f"   slowest: {r:5.2f}x {what}")
    print()


def part3() -> None:
    print("3. scale (NYC, seed 1): default vs offline-evolved objective")
    print(f"{'scenario':20} {'default_s':>9} {'code_s':>8} {'ratio':>6} {'ms/request':>10}")
    text = EVOLVED.read_text(encoding="utf-8")
    per_request = {}
    for spec in ("P400_C200_T1200", "P2000_C1000_T3600", "P6000_C2000_T3600"):
        sc = resolve_scenario("nyc", spec, seed=1)
        td, _ = timed(sc, manual_objective("default"), 1)
        tc, rc = timed(sc, CodeObjective.from_text(text, "evolved"), 1)
        per_request[spec] = td / len(sc.requests)
        print(
            f"{spec:20} {td:9.3f} {tc:8.3f} {tc / td:6.2f} {1000 * per_request[spec]:10.3f}"
            f"  fallbacks {rc.metrics.get('fallbacks', 0)}"
        )
    growth = per_request["P6000_C2000_T3600"] / per_request["P2000_C1000_T3600"]
    print(f"   default per request P6000 / P2000: {growth:.2f} (target <= 3)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one repeat, no scale series")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    repeat = 1 if args.quick else args.repeat
    files = sorted(CORPUS.glob("*.txt"))
    part1(repeat)
    if files:
        part2(repeat, files)
    else:
        print(f"2. no corpus at {CORPUS}\n")
    if not args.quick:
        part3()


if __name__ == "__main__":
    main()
