"""FunSearch and EoH (offline proposer, no LLM) on S2 and S9 of both cities (`paper` semantics).

Each search runs on the scenario with the paper's budget (FunSearch: 20 samples; EoH: population
5, 10 generations, E1/E2/M1/M2 x 5 offspring each), then the best priority function is simulated
on the same scenario. Printed per row: mean wait of the best program, the paper's value (Tables
1-2; the prose of section 5.2 swaps FunSearch and EoH on NYC S9, the table is used), nearest-taxi
greedy for scale, search wall time, queries and distinct programs simulated. With `--runs 3` the
mean over seeds 0..2 is shown, as the paper averages three runs.
Run by hand: `.venv/bin/python benchmarks/bench_llm_search.py [--runs 3] [--json out.json]`.
"""

from __future__ import annotations

import argparse
import json
import time

from modevolve.baselines.llm_search import run_search
from modevolve.cities import load_city
from modevolve.dispatch.greedy import GreedyDispatcher
from modevolve.scenarios import suite_scenario
from modevolve.sim import check_invariants, simulate

PAPER = {  # (city, scenario, method) -> mean wait (min), Tables 1 and 2
    ("nyc", "S2", "funsearch"): 1.74,
    ("nyc", "S9", "funsearch"): 10.27,
    ("nyc", "S2", "eoh"): 1.58,
    ("nyc", "S9", "eoh"): 8.98,
    ("chicago", "S2", "funsearch"): 10.70,
    ("chicago", "S9", "funsearch"): 21.74,
    ("chicago", "S2", "eoh"): 10.83,
    ("chicago", "S9", "eoh"): 19.79,
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="S2,S9")
    ap.add_argument("--cities", default="nyc,chicago")
    ap.add_argument("--methods", default="funsearch,eoh")
    ap.add_argument("--runs", type=int, default=1, help="seeds 0..runs-1, mean reported")
    ap.add_argument("--json", help="also write the rows to this file")
    args = ap.parse_args()
    rows = []
    head = f"{'city':8} {'scen':4} {'method':10} {'wait_min':>8} {'paper':>6} {'greedy':>6}"
    print(f"{head} {'search_s':>8} {'queries':>7} {'sims':>5} {'invalid':>7}")
    for name in args.cities.split(","):
        city = load_city(name)
        for key in args.scenarios.split(","):
            sc = suite_scenario(city, key)
            greedy = simulate(sc, GreedyDispatcher()).metrics["mean_wait_min"]
            for method in args.methods.split(","):
                waits, walls, queries, sims, invalid = [], [], 0, 0, 0
                for seed in range(args.runs):
                    t0 = time.perf_counter()
                    res = run_search(method, sc, "offline", seed=seed)
                    walls.append(time.perf_counter() - t0)
                    result = simulate(sc, res.planner())
                    problems = check_invariants(result)
                    if problems:
                        raise SystemExit(f"{name} {key} {method}: {problems[:3]}")
                    waits.append(float(result.metrics["mean_wait_min"]))
                    queries += len(res.samples)
                    sims += res.evaluations
                    invalid += res.tally.invalid
                wait = sum(waits) / len(waits)
                wall = sum(walls) / len(walls)
                paper = PAPER.get((name, key, method), float("nan"))
                row = {
                    "city": name,
                    "scenario": key,
                    "method": method,
                    "proposer": "offline proposer (no LLM)",
                    "mean_wait_min": wait,
                    "waits_min": waits,
                    "paper_min": paper,
                    "greedy_min": float(greedy),
                    "search_wall_s": wall,
                    "queries": queries // args.runs,
                    "simulations": sims // args.runs,
                    "invalid": invalid,
                }
                rows.append(row)
                print(
                    f"{name:8} {key:4} {method:10} {wait:8.2f} {paper:6.2f} {greedy:6.2f} "
                    f"{wall:8.1f} {row['queries']:7d} {row['simulations']:5d} {invalid:7d}",
                    flush=True,
                )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)


if __name__ == "__main__":
    main()
