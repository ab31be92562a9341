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
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from statistics import fmean

SHAPE = "P65_C80_T600"
SCRIPT = str(Path(sys.executable).with_name("modevolve"))
ENV = {**os.environ, "COLUMNS": "120"}


def run(*args: str) -> None:
    subprocess.run([SCRIPT, *args], check=True, capture_output=True, text=True, env=ENV)


def simulate(city: str, seed: int, out: Path, *args: str) -> dict[str, float]:
    run("simulate", "--city", city, "--scenario", SHAPE, "--seed", str(seed), "--json", str(out),
        "--semantics", "online", *args)  # fmt: skip
    m: dict[str, float] = json.loads(out.read_text())
    return m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--cities", default="nyc,chicago")
    ap.add_argument("--population", default="5")
    ap.add_argument("--iterations", default="4")
    args = ap.parse_args()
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
                run("evolve", "--city", city, "--scenario", SHAPE, "--seed", str(s),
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
