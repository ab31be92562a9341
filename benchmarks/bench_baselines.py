"""Baselines on S2 and S9 of both cities (`paper` semantics): mean wait and wall time per method.

Full RL and RL-Seq are trained here first (seed 0, default settings, no cache; training time is
printed per city); their rows show the paper's values (Tables 1-2) beside ours. The clairvoyant
reference is seeded with every other method's run, so it is at most each of them; the lower
bound is `wait_lower_bound`. Run by hand: `.venv/bin/python benchmarks/bench_baselines.py`
(RL-Seq rows need torch: `pip install 'modevolve[rl]'`).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from modevolve.baselines.clairvoyant import simulate_clairvoyant, wait_lower_bound
from modevolve.baselines.full_rl import FullRLPlanner, FullRLSettings, train_full_rl
from modevolve.baselines.insertion import InsertionPlanner
from modevolve.cities import load_city
from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import ModevolveError
from modevolve.scenarios import suite_scenario
from modevolve.sim import check_invariants, simulate

PAPER = {  # (city, scenario, method) -> mean wait (min), Tables 1 and 2
    ("nyc", "S2", "full-rl"): 2.35,
    ("nyc", "S9", "full-rl"): 6.82,
    ("nyc", "S2", "rl-seq"): 4.37,
    ("nyc", "S9", "rl-seq"): 10.35,
    ("chicago", "S2", "full-rl"): 13.43,
    ("chicago", "S9", "full-rl"): 20.03,
    ("chicago", "S2", "rl-seq"): 10.87,
    ("chicago", "S9", "rl-seq"): 24.63,
    ("nyc", "S2", "default"): 4.99,
    ("nyc", "S9", "default"): 9.27,
    ("chicago", "S2", "default"): 13.79,
    ("chicago", "S9", "default"): 25.01,
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="S2,S9")
    ap.add_argument("--json", help="also write the rows to this file")
    args = ap.parse_args()
    try:
        from modevolve.baselines.rl_seq import RLSeqPlanner, RLSeqSettings, require_torch

        require_torch()
        have_torch = True
    except ModevolveError:  # torch missing: RL-Seq rows are skipped
        have_torch = False
    rows = []
    print(f"{'city':8} {'scen':4} {'method':12} {'wait_min':>8} {'paper':>6} {'wall_s':>7}")
    for name in ("nyc", "chicago"):
        city = load_city(name)
        t0 = time.perf_counter()
        table = train_full_rl(city, FullRLSettings(), np.random.default_rng(0), seed=0)
        print(f"# {name}: Full RL trained in {time.perf_counter() - t0:.1f} s", flush=True)
        planners = {
            "greedy": GreedyDispatcher(),
            "default": TwoLevelDispatcher(),
            "insertion": InsertionPlanner(),
            "full-rl": FullRLPlanner(table),
        }
        if have_torch:
            from modevolve.baselines.rl_seq import train_rl_seq

            t0 = time.perf_counter()
            policy = train_rl_seq(city, RLSeqSettings(), np.random.default_rng(0), seed=0)
            print(f"# {name}: RL-Seq trained in {time.perf_counter() - t0:.1f} s", flush=True)
            planners["rl-seq"] = RLSeqPlanner(policy)
        for key in args.scenarios.split(","):
            sc = suite_scenario(city, key)
            results = []
            for method, planner in planners.items():
                t0 = time.perf_counter()
                res = simulate(sc, planner)
                wall = time.perf_counter() - t0
                assert check_invariants(res) == [], method
                results.append(res)
                rows.append((name, key, method, res.mean_wait_min, wall))
            t0 = time.perf_counter()
            ref = simulate_clairvoyant(sc, seeds=results)
            rows.append((name, key, "clairvoyant", ref.mean_wait_min, time.perf_counter() - t0))
            t0 = time.perf_counter()
            rows.append((name, key, "lower-bound", wait_lower_bound(sc), time.perf_counter() - t0))
            for r in rows[-len(planners) - 2 :]:
                paper = PAPER.get((r[0], r[1], r[2]))
                ptxt = f"{paper:6.2f}" if paper is not None else f"{'':6}"
                print(f"{r[0]:8} {r[1]:4} {r[2]:12} {r[3]:8.2f} {ptxt} {r[4]:7.2f}", flush=True)
    if args.json:
        keys = ("city", "scenario", "method", "mean_wait_min", "wall_s")
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump([dict(zip(keys, r, strict=True)) for r in rows], fh, indent=2)


if __name__ == "__main__":
    main()
