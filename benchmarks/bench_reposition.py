"""Repositioning idle taxis (issue 24): `--reposition none|lp|lookahead` on the S2, S6 and S9
shapes of NYC and Chicago, online semantics (decisions every 30 s), first-job-wait objective,
generated scenario seeds 0-4 (`--scenario P65_C80_T600 --seed k`, ...).

Each run is one `modevolve simulate --json` process (the installed console script). Printed: a
Markdown table, per city and shape the mean over the seeds of the mean wait (min), the empty
driving per served request (s, to pickups and on moves) and the repositioning moves, and the
change of the mean wait against `none`. Run by hand:
`python benchmarks/bench_reposition.py [--seeds 0,1,2,3,4] [--cities nyc,chicago]`.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from statistics import fmean

from cli_runs import simulate_json

SHAPES = {"S2": "P65_C80_T600", "S6": "P150_C100_T900", "S9": "P200_C100_T1200"}
POLICIES = ("none", "lp", "lookahead")


def simulate(city: str, shape: str, seed: int, policy: str, out: Path) -> dict[str, float]:
    return simulate_json(out, "--city", city, "--scenario", shape, "--seed", str(seed),
                         "--semantics", "online", "--objective", "first-job-wait",
                         "--reposition", policy)  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="0,1,2,3,4")
    ap.add_argument("--cities", default="nyc,chicago")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    print(f"online, first-job-wait, seeds {args.seeds}; wait in min, empty per served in s\n")
    head = " | ".join(f"{p} wait | {p} empty/served" for p in POLICIES)
    print(f"| city | scenario | {head} | lp vs none | lookahead vs none | lp moves |")
    print("|" + "---|" * (5 + 2 * len(POLICIES)))
    with tempfile.TemporaryDirectory() as tmp:
        for city in args.cities.split(","):
            for key, shape in SHAPES.items():
                cells: dict[str, tuple[float, float, float]] = {}
                for policy in POLICIES:
                    runs = [
                        simulate(city, shape, s, policy, Path(tmp) / f"{policy}{s}.json")
                        for s in seeds
                    ]
                    cells[policy] = (
                        fmean(r["mean_wait_min"] for r in runs),
                        fmean(r["empty_per_served_s"] for r in runs),
                        fmean(r["reposition_moves"] for r in runs),
                    )
                base = cells["none"][0]
                row = " | ".join(f"{w:.2f} | {e:.0f}" for w, e, _ in cells.values())
                gain = [f"{100 * (cells[p][0] / base - 1):+.0f}%" for p in ("lp", "lookahead")]
                print(
                    f"| {city} | {key} {shape} | {row} | {gain[0]} | {gain[1]} | "
                    f"{cells['lp'][2]:.0f} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
