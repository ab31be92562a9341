"""Held-out repositioning table (issue 24): `--reposition none|lp|lookahead` on the test
instances `--scenario-seed 20..39` (never used to tune anything: the window and the target
threshold were chosen on seeds 100-103), online semantics, first-job-wait, for the S6 and S9
shapes and the morning-peak hour of a day (`DAY_P100000_C2000_H08-09`) of NYC and Chicago.

Each run is one `modevolve simulate --json` process (the installed console script). Printed per
city and shape: the mean over the instances of each policy's mean wait (min) with a 95% interval
(Student t over the instances), its empty driving per served request (s), the change of `lp`
against `none` and the two-sided paired Wilcoxon signed-rank p-value of `lp` against `none`
(`scipy.stats.wilcoxon` on the per-instance mean waits). Run by hand:
`nice python benchmarks/bench_reposition_heldout.py [--seeds 20-39] [--cities nyc,chicago]
[--shapes S6,S9,DAY_P100000_C2000_H08-09] [--jobs 2]`.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from statistics import fmean

from scipy import stats

from cli_runs import mean_interval, simulate_json

SHAPES = ("S6", "S9", "DAY_P100000_C2000_H08-09")
POLICIES = ("none", "lp", "lookahead")


def simulate(city: str, shape: str, seed: int, policy: str, out: Path) -> dict[str, float]:
    return simulate_json(out, "--city", city, "--scenario", shape, "--scenario-seed", str(seed),
                         "--semantics", "online", "--objective", "first-job-wait",
                         "--reposition", policy)  # fmt: skip


def seeds_of(text: str) -> list[int]:
    if "-" in text and "," not in text:
        a, b = (int(x) for x in text.split("-"))
        return list(range(a, b + 1))
    return [int(s) for s in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="20-39")
    ap.add_argument("--cities", default="nyc,chicago")
    ap.add_argument("--shapes", default=",".join(SHAPES))
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    seeds = seeds_of(args.seeds)
    print(f"held-out: online, first-job-wait, --scenario-seed {args.seeds} ({len(seeds)} each)")
    print("wait: mean over instances of the mean wait (min) ± 95% interval; empty/served in s\n")
    head = " | ".join(f"{p} wait | {p} empty/served" for p in POLICIES)
    print(f"| city | scenario | {head} | lp vs none | Wilcoxon p (lp vs none) |")
    print("|" + "---|" * (4 + 2 * len(POLICIES)))
    with tempfile.TemporaryDirectory() as tmp, ThreadPoolExecutor(args.jobs) as pool:
        for city in args.cities.split(","):
            for shape in args.shapes.split(","):
                jobs = {
                    (p, s): pool.submit(
                        simulate, city, shape, s, p, Path(tmp) / f"{city}{shape}{p}{s}.json"
                    )
                    for p in POLICIES
                    for s in seeds
                }
                runs = {k: f.result() for k, f in jobs.items()}
                waits = {p: [runs[p, s]["mean_wait_min"] for s in seeds] for p in POLICIES}
                cells = []
                for p in POLICIES:
                    mean, half = mean_interval(waits[p])
                    empty = fmean(runs[p, s]["empty_per_served_s"] for s in seeds)
                    cells.append(f"{mean:.2f} ± {half:.2f} | {empty:.0f}")
                gain = 100 * (fmean(waits["lp"]) / fmean(waits["none"]) - 1)
                diff = [a - b for a, b in zip(waits["lp"], waits["none"], strict=True)]
                pval = float(stats.wilcoxon(diff).pvalue) if any(diff) else math.nan
                print(
                    f"| {city} | {shape} | {' | '.join(cells)} | {gain:+.0f}% | {pval:.2g} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
