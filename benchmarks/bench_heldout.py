"""The hybrid's held-out table (README "Held-out evaluation"): Ours (best) trained on seeds 0-4,
validated on 5-9 at a budget, its policy against insertion and first-job-wait on the same test
instances 20-39, offline proposer. Run by hand (2 cores are shared; about a minute per cell at
budget 55):

    .venv/bin/python benchmarks/bench_heldout.py                       # S2 of both cities
    .venv/bin/python benchmarks/bench_heldout.py --city nyc --budget 440
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
from pathlib import Path

from modevolve.cities import load_city
from modevolve.evolve import EvolveSettings, evolve
from modevolve.evolve.heldout import HeldOut
from modevolve.instance_sets import InstanceSets
from modevolve.proposers import OfflineProposer
from modevolve.registry import run_method
from modevolve.sim import Semantics


def cell(city: str, shape: str, semantics: Semantics, budget: int, out: Path) -> str:
    """One row: training mean (first-job-wait's), test means and wins of the policy."""
    sets = InstanceSets.from_options("0-4", "5-9", "20-39")
    held = HeldOut.build(load_city(city), shape, sets)
    settings = EvolveSettings(preset="best", semantics=semantics)
    run_dir = out / f"{city}-{shape}-{semantics}-{budget}"
    s = evolve(
        held.train[0], OfflineProposer(0), settings, run_dir, held_out=held, budget=budget
    ).summary
    policy = [t["mean_wait_min"] for t in s["test_per_instance"]]
    ins = [run_method(sc, "insertion", semantics=semantics).mean_wait_min for sc in held.test]
    fjw = [
        run_method(sc, "two-level", semantics=semantics, objective="first-job-wait").mean_wait_min
        for sc in held.test
    ]

    def wins(other: list[float]) -> str:
        better = sum(a < b for a, b in zip(policy, other, strict=True))
        return f"{better}/{sum(a > b for a, b in zip(policy, other, strict=True))}"

    m = statistics.fmean
    return (
        f"| {city}, {semantics} | {budget} | {s['train_mean_wait_min']:.3f} "
        f"({s['first_job_wait_mean_wait_min']:.3f}) | {m(policy):.3f} | {m(ins):.3f} | "
        f"{m(fjw):.3f} | {wins(ins)}, {wins(fjw)} |"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--city", action="append", help="nyc, chicago (default both)")
    ap.add_argument("--scenario", default="S2")
    ap.add_argument("--budget", type=int, default=55)
    ap.add_argument("--out", type=Path, default=None, help="run directories (default: temp)")
    args = ap.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="heldout-"))
    print("| cell | budget | train (fjw) | policy, test | insertion, test | first-job-wait, test "
          "| policy better / worse than insertion, fjw |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for city in args.city or ["chicago", "nyc"]:
        for semantics in ("paper", "online"):
            print(cell(city, args.scenario, semantics, args.budget, out), flush=True)


if __name__ == "__main__":
    main()
