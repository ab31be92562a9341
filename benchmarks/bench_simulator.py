"""Simulator throughput with the greedy dispatcher (by hand: `make bench` or run this file).

Reports simulations per second and requests per second on S9 of both cities and on a generated
scenario ten times larger (P2000_C1000_T1200), in both semantics. The ratio column compares each
scenario's per-request cost with S9's, measured in the same run.
"""

from __future__ import annotations

import time

from modevolve.dispatch import GreedyDispatcher
from modevolve.scenarios import make_scenario, suite_scenario
from modevolve.sim import simulate


def bench(sc, semantics: str, repeat: int) -> tuple[float, float]:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        simulate(sc, GreedyDispatcher(), semantics=semantics)
        best = min(best, time.perf_counter() - t0)
    return best, len(sc.requests) / best


def main() -> None:
    head = ("city", "scenario", "semantics", "sim_s", "req/s", "per-req vs S9")
    print(f"{head[0]:8} {head[1]:22} {head[2]:9} {head[3]:>8} {head[4]:>10} {head[5]:>14}")
    for city in ("nyc", "chicago"):
        base: dict[str, float] = {}
        for label, sc, repeat in (
            ("S9 P200_C100_T1200", suite_scenario(city, "S9"), 20),
            ("P2000_C1000_T1200", make_scenario(city, 2000, 1000, 1200, seed=1), 3),
        ):
            for semantics in ("paper", "online"):
                sec, rps = bench(sc, semantics, repeat)
                per_req = sec / len(sc.requests)
                base.setdefault(semantics, per_req)
                ratio = per_req / base[semantics]
                print(f"{city:8} {label:22} {semantics:9} {sec:8.4f} {rps:10.0f} {ratio:14.2f}")


if __name__ == "__main__":
    main()
