"""Evolved assignment + repositioning objectives (issue 24, `evolve --reposition evolved`)
against first-job-wait with the rebalancing LP, on the S2 shape of NYC and Chicago, online
semantics, generated scenario seeds 0-4 (`--scenario P65_C80_T600 --seed k`).

Per city and seed, three processes of the installed console script:
`simulate --objective first-job-wait --reposition none|lp` and
`evolve --proposer offline --reposition evolved` (population and iterations below; the search
runs on that instance, so the evolved number is in-sample, as the paper's per-instance runs),
then `simulate --objective RUN/best/steps --reposition RUN/best/reposition.py` replays the best
individual for its empty driving (its wait must equal the run's best). Printed: a Markdown
table of the mean wait (min) and empty driving per served request (s) per cell, and the means.
Run by hand: `python benchmarks/bench_reposition_evolved.py [--seeds 0,1,2,3,4]
[--cities nyc,chicago] [--population 5] [--iterations 4]`.

Held out: `--test-seeds 20-39` evolves once per city on the first of `--seeds` (the training
instance) and applies the run's policy (`simulate --objective RUN_DIR --scenario SHAPE
--scenario-seed k`: its assignment genes re-queried on the new instance and its repositioning
gene) to each test instance it never saw, beside first-job-wait with `none` and with `lp` on the
same instances: mean wait with a 95% interval, empty driving per served request, and the
Wilcoxon signed-rank p of evolved against fjw+lp over the test instances. `--shape` picks the
shape (default S2; S6, S9, or a day window such as `DAY_P50000_C1000_H08-09_S`, the morning
peak hour of a day with taxis spread by demand), `--preset` the evolution's preset (default
paper; `best` solves level 1 in rounds, pricing a taxi's later passengers from its real state).
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from statistics import fmean

from cli_runs import mean_interval, run_cli, simulate_json

SHAPE = "P65_C80_T600"


def interval(xs: list[float]) -> str:
    """Mean [95% Student-t interval] of `xs`."""
    m, h = mean_interval(xs)
    return f"{m:.2f} [{m - h:.2f}, {m + h:.2f}]"


def simulate(city: str, seed: int, out: Path, *args: str) -> dict[str, float]:
    return simulate_json(out, "--city", city, "--scenario", SHAPE, "--seed", str(seed),
                         "--semantics", "online", *args)  # fmt: skip


def simulate_args(city: str, out: Path, *args: str) -> dict[str, float]:
    """One `simulate --json` process with `args` (its own scenario options)."""
    return simulate_json(out, "--city", city, "--semantics", "online", *args)


def held_out(args: argparse.Namespace) -> None:
    """The policy evolved on one training instance, on test instances it never saw."""
    from scipy.stats import wilcoxon

    lo, _, hi = args.test_seeds.partition("-")
    tests = list(range(int(lo), int(hi or lo) + 1))
    train = int(args.seeds.split(",")[0])
    print(f"shape {args.shape}, online; evolved on scenario seed {train} (offline proposer, "
          f"preset {args.preset}, "
          f"population {args.population}, {args.iterations} iterations), tested on seeds "
          f"{tests[0]}-{tests[-1]}; wait in min, empty per served in s\n")  # fmt: skip
    print("| city | fjw none wait | fjw+lp wait | evolved policy wait | evolved vs fjw+lp | "
          "p (Wilcoxon, evolved vs fjw+lp) | empty/served none, lp, evolved |")  # fmt: skip
    print("|" + "---|" * 7)
    with tempfile.TemporaryDirectory() as tmp:
        for city in args.cities.split(","):
            t = Path(tmp) / city
            t.mkdir()
            rd = t / "run"
            run_cli("evolve", "--city", city, "--scenario", args.shape, "--scenario-seed",
                str(train), "--semantics", "online", "--proposer", "offline", "--preset",
                args.preset, "--population",
                args.population, "--iterations", args.iterations, "--reposition", "evolved",
                "--run-dir", str(rd), "--workers", "1")  # fmt: skip
            cols: list[list[dict[str, float]]] = [[], [], []]
            for k in tests:
                sc = ["--scenario-seed", str(k)]
                fjw = ["--scenario", args.shape, *sc, "--objective", "first-job-wait"]
                cols[0].append(simulate_args(city, t / f"n{k}.json", *fjw))
                cols[1].append(simulate_args(city, t / f"l{k}.json", *fjw, "--reposition", "lp"))
                ev = ["--objective", str(rd), "--scenario", args.shape, *sc]
                cols[2].append(simulate_args(city, t / f"e{k}.json", *ev))
            waits = [[c["mean_wait_min"] for c in col] for col in cols]
            empty = [fmean(c["empty_per_served_s"] for c in col) for col in cols]
            gain = 100 * (fmean(waits[2]) / fmean(waits[1]) - 1)
            p = float(wilcoxon(waits[2], waits[1]).pvalue)
            print(f"| {city} | {interval(waits[0])} | {interval(waits[1])} | "
                  f"{interval(waits[2])} | {gain:+.1f}% | {p:.3g} | "
                  f"{empty[0]:.0f}, {empty[1]:.0f}, {empty[2]:.0f} |", flush=True)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--cities", default="nyc,chicago")
    ap.add_argument("--population", default="5")
    ap.add_argument("--iterations", default="4")
    ap.add_argument("--test-seeds", default=None, help="A-B: the held-out table")
    ap.add_argument("--shape", default="S2", help="held-out table: the scenario shape")
    ap.add_argument("--preset", default="paper", help="held-out table: evolve's preset")
    args = ap.parse_args()
    if args.test_seeds:
        held_out(args)
        return
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"S2 shape {SHAPE}, online, seeds {args.seeds}; wait in min, empty per served in s")
    print(f"evolve: offline proposer, population {args.population}, {args.iterations} iterations\n")
    print("| city | seed | fjw none wait | fjw none empty | fjw+lp wait | fjw+lp empty | "
          "evolved wait | evolved empty | evolved vs fjw+lp | evolved empty / none |")  # fmt: skip
    print("|" + "---|" * 10)
    with tempfile.TemporaryDirectory() as tmp:
        for city in args.cities.split(","):
            rows = []
            for s in seeds:
                t = Path(tmp) / f"{city}{s}"
                t.mkdir()
                none = simulate(city, s, t / "none.json", "--objective", "first-job-wait")
                lp = simulate(city, s, t / "lp.json", "--objective", "first-job-wait",
                              "--reposition", "lp")  # fmt: skip
                rd = t / "run"
                run_cli("evolve", "--city", city, "--scenario", SHAPE, "--seed", str(s),
                    "--semantics", "online", "--proposer", "offline", "--population",
                    args.population, "--iterations", args.iterations, "--reposition", "evolved",
                    "--run-dir", str(rd), "--workers", "1")  # fmt: skip
                ev = simulate(city, s, t / "ev.json", "--objective", str(rd / "best" / "steps"),
                              "--reposition", str(rd / "best" / "reposition.py"))  # fmt: skip
                best = json.loads((rd / "summary.json").read_text())["best_mean_wait_min"]
                if abs(best - ev["mean_wait_min"]) > 1e-9:
                    raise SystemExit(f"{city} seed {s}: replay {ev['mean_wait_min']} != {best}")
                cells = (none, lp, ev)
                rows.append(cells)
                vals = " | ".join(f"{c['mean_wait_min']:.2f} | {c['empty_per_served_s']:.0f}"
                                  for c in cells)  # fmt: skip
                gain = 100 * (ev["mean_wait_min"] / lp["mean_wait_min"] - 1)
                ratio = ev["empty_per_served_s"] / none["empty_per_served_s"]
                print(f"| {city} | {s} | {vals} | {gain:+.0f}% | {ratio:.2f}x |", flush=True)
            means = [
                (fmean(r[k]["mean_wait_min"] for r in rows),
                 fmean(r[k]["empty_per_served_s"] for r in rows))
                for k in range(3)
            ]  # fmt: skip
            vals = " | ".join(f"**{w:.2f}** | **{e:.0f}**" for w, e in means)
            gain = 100 * (means[2][0] / means[1][0] - 1)
            ratio = means[2][1] / means[0][1]
            print(f"| {city} | mean | {vals} | {gain:+.0f}% | {ratio:.2f}x |", flush=True)


if __name__ == "__main__":
    main()
