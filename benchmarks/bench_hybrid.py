"""Is the hybrid the best method? Ours (paper / best preset) against the LLM-only searches.

For each cell (city x scenario x semantics) it runs, with the offline proposer (no LLM):
Ours (paper) and Ours (best) (`modevolve evolve --preset paper|best`, one evolution per seed,
its best individual's mean wait), FunSearch and EoH (greedy by an evolved priority, one search
per seed), insertion, first-job-wait and the clairvoyant reference (deterministic, once). Printed:
mean and range over the seeds, and the time each took. The transfer table scores the objective
evolved with seed 0 (its per-step files, replayed with its preset) on five held-out seeds of the
same shape (generated seeds 1..5) and on the other scenarios of the same city, beside the
default objective and first-job-wait.

Every result is appended to `OUT/results.jsonl` as it finishes; a rerun skips what is there (a
killed run resumes; `--report` only prints). Run by hand, one process (2 cores are shared):

    .venv/bin/python benchmarks/bench_hybrid.py --quick            # S2 of both cities, 1 seed
    .venv/bin/python benchmarks/bench_hybrid.py --out runs/hybrid  # S2, S6, S9, 3 seeds
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from modevolve.dispatch.code_objective import StepwiseObjective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.presets import get_preset
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.evolve import EvolveSettings, evolve
from modevolve.proposers import OfflineProposer
from modevolve.registry import run_method
from modevolve.scenarios import SUITE, Scenario, make_scenario, suite_scenario
from modevolve.sim import simulate

SEEDED = ("ours-paper", "ours-best", "funsearch", "eoh")
FIXED = ("insertion", "first-job-wait", "clairvoyant")
LABELS = {
    "ours-paper": "Ours (paper)",
    "ours-best": "Ours (best)",
    "funsearch": "FunSearch",
    "eoh": "EoH",
    "insertion": "insertion",
    "first-job-wait": "first-job-wait",
    "clairvoyant": "clairvoyant (reference)",
}
HELD_OUT_SEEDS = (1, 2, 3, 4, 5)


class Store:
    """Results as JSON lines keyed by (kind, city, scenario, semantics, method, seed, target)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.rows: dict[tuple, dict[str, Any]] = {}
        if path.exists():
            for line in path.read_text(encoding="utf-8").splitlines():
                if line.strip():
                    row = json.loads(line)
                    self.rows[self.key(row)] = row

    @staticmethod
    def key(row: dict[str, Any]) -> tuple:
        cols = ("kind", "city", "scenario", "semantics", "method", "seed", "target")
        return tuple(row.get(k) for k in cols)

    def get(self, **row: Any) -> dict[str, Any] | None:
        return self.rows.get(self.key(row))

    def run(self, fn: Callable[[], float], **row: Any) -> dict[str, Any]:
        """The stored row, or run `fn` (mean wait in minutes), time it and store it."""
        done = self.get(**row)
        if done is not None:
            return done
        t0 = time.perf_counter()
        value = float(fn())
        out = {**row, "mean_wait_min": value, "wall_s": time.perf_counter() - t0}
        self.rows[self.key(out)] = out
        with self.path.open("a", encoding="utf-8") as fh:
            fh.write(json.dumps(out) + "\n")
        print(
            f"  {row['kind']} {row['city']} {row['scenario']} {row['semantics']} "
            f"{row['method']} seed={row.get('seed')} {row.get('target') or ''}: "
            f"{value:.3f} min ({out['wall_s']:.1f} s)",
            flush=True,
        )
        return out


def evolve_dir(out: Path, city: str, scen: str, sem: str, method: str, seed: int) -> Path:
    return out / "evolve" / f"{city}-{scen}-{sem}-{method}-{seed}"


def run_cell(store: Store, out: Path, city: str, scen: str, sem: str, seeds: list[int]) -> None:
    sc = suite_scenario(city, scen)
    cell = {"kind": "cell", "city": city, "scenario": scen, "semantics": sem}
    for method in FIXED:

        def fixed(method: str = method) -> float:
            if method == "first-job-wait":
                return run_method(sc, "two-level", semantics=sem, objective=method).mean_wait_min
            return run_method(sc, method, semantics=sem).mean_wait_min

        store.run(fixed, **cell, method=method, seed=None, target=None)
    for method in SEEDED:
        for seed in seeds:

            def seeded(method: str = method, seed: int = seed) -> float:
                if method.startswith("ours-"):
                    settings = EvolveSettings(
                        seed=seed, semantics=sem, workers=1, preset=method.removeprefix("ours-")
                    )
                    run_dir = evolve_dir(out, city, scen, sem, method, seed)
                    res = evolve(
                        sc,
                        OfflineProposer(seed),
                        settings,
                        run_dir,
                        resume=(run_dir / "config.json").exists(),
                    )
                    return float(res.best.mean_wait_min)
                return run_method(
                    sc, method, semantics=sem, seed=seed, proposer="offline"
                ).mean_wait_min

            store.run(seeded, **cell, method=method, seed=seed, target=None)


def held_out(city: str, scen: str, others: list[str]) -> list[tuple[str, Scenario]]:
    p, c, t = SUITE[scen]
    sets = [(f"P{p}_C{c}_T{t} seed {s}", make_scenario(city, p, c, t, seed=s)) for s in
            HELD_OUT_SEEDS]  # fmt: skip
    sets += [(o, suite_scenario(city, o)) for o in others if o != scen]
    return sets


def run_transfer(
    store: Store, out: Path, city: str, scen: str, sem: str, others: list[str]
) -> None:
    base = {"kind": "transfer", "city": city, "scenario": scen, "semantics": sem, "seed": 0}
    for target, sc in held_out(city, scen, others):
        for method in ("ours-paper", "ours-best", "default", "first-job-wait"):
            if method.startswith("ours-"):
                run_dir = evolve_dir(out, city, scen, sem, method, 0)
                if not (run_dir / "best" / "steps").is_dir():
                    continue

            def replay(method: str = method, sc: Scenario = sc) -> float:
                if method.startswith("ours-"):
                    steps = StepwiseObjective(evolve_dir(out, city, scen, sem, method, 0) / "best"
                                              / "steps")  # fmt: skip
                    mode = get_preset(steps.preset or "paper").level1_mode
                    planner = TwoLevelDispatcher(steps, level1_mode=mode)
                else:
                    planner = TwoLevelDispatcher(manual_objective(method))
                return simulate(sc, planner, semantics=sem).mean_wait_min

            store.run(replay, **base, method=method, target=target)


def fmt(vals: list[float]) -> str:
    if not vals:
        return "-"
    if len(vals) == 1:
        return f"{vals[0]:.2f}"
    return f"{np.mean(vals):.2f} ({min(vals):.2f}-{max(vals):.2f})"


def report(store: Store, cities: list[str], scens: list[str], sems: list[str]) -> None:
    for sem in sems:
        cols = [(c, s) for c in cities for s in scens]
        print(f"\n## {sem} semantics: mean wait (min), mean (range) over seeds; [seconds]")
        print("| method | " + " | ".join(f"{c} {s}" for c, s in cols) + " |")
        print("|---" * (len(cols) + 1) + "|")
        means: dict[tuple[str, str, str], float] = {}
        for method in (*SEEDED, *FIXED):
            cells = []
            for c, s in cols:
                rows = [r for r in store.rows.values() if r["kind"] == "cell" and r["city"] == c
                        and r["scenario"] == s and r["semantics"] == sem
                        and r["method"] == method]  # fmt: skip
                vals = [r["mean_wait_min"] for r in rows]
                secs = sum(r["wall_s"] for r in rows) / max(len(rows), 1)
                if vals:
                    means[(method, c, s)] = float(np.mean(vals))
                cells.append(f"{fmt(vals)} [{secs:.0f}]" if vals else "-")
            print(f"| {LABELS[method]} | " + " | ".join(cells) + " |")
        verdict = []
        for c, s in cols:
            best = means.get(("ours-best", c, s))
            others = [v for (m, cc, ss), v in means.items() if (cc, ss) == (c, s)
                      and m not in ("ours-best", "clairvoyant")]  # fmt: skip
            if best is not None and others:
                gap = best - min(others)
                verdict.append(f"{c} {s}: {'best' if gap <= 1e-9 else f'+{gap:.2f} min'}")
        if verdict:
            print("Ours (best) vs the best other method: " + "; ".join(verdict))
    rows = [r for r in store.rows.values() if r["kind"] == "transfer"]
    if not rows:
        return
    print("\n## transfer: objective evolved with seed 0, replayed on held-out sets (mean wait)")
    print("| evolved on | semantics | held-out set | Ours (paper) | Ours (best) | default | "
          "first-job-wait |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    groups: dict[tuple, dict[str, float]] = {}
    for r in rows:
        groups.setdefault((r["city"], r["scenario"], r["semantics"], r["target"]), {})[
            r["method"]
        ] = r["mean_wait_min"]
    methods = ("ours-paper", "ours-best", "default", "first-job-wait")
    for (c, s, sem, target), vals in sorted(groups.items()):
        cells = [f"{vals[m]:.2f}" if m in vals else "-" for m in methods]
        print(f"| {c} {s} | {sem} | {target} | " + " | ".join(cells) + " |")
    print("\n## transfer summary: held-out sets (the 5 seeds of the shape as one set, mean)")
    print("| evolved on | semantics | held-out set | Ours (paper) | Ours (best) | default | "
          "first-job-wait | Ours (best) - first-job-wait |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    sets: dict[tuple, dict[str, list[float]]] = {}
    for (c, s, sem, target), vals in groups.items():
        name = "5 held-out seeds" if target.startswith("P") else target
        for m, v in vals.items():
            sets.setdefault((c, s, sem, name), {}).setdefault(m, []).append(v)
    for (c, s, sem, name), vals in sorted(sets.items()):
        mean = {m: float(np.mean(v)) for m, v in vals.items()}
        cells = [f"{mean[m]:.2f}" if m in mean else "-" for m in methods]
        diff = mean.get("ours-best", np.nan) - mean.get("first-job-wait", np.nan)
        print(f"| {c} {s} | {sem} | {name} | " + " | ".join(cells) + f" | {diff:+.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cities", default="nyc,chicago")
    ap.add_argument("--scenarios", default="S2,S6,S9")
    ap.add_argument("--semantics", default="paper,online")
    ap.add_argument("--seeds", type=int, default=3, help="evolution / search seeds 0..N-1")
    ap.add_argument("--quick", action="store_true", help="S2 only, 1 seed, no transfer")
    ap.add_argument("--no-transfer", action="store_true")
    ap.add_argument("--report", action="store_true", help="only print what is stored")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_hybrid"))
    args = ap.parse_args()
    cities = args.cities.split(",")
    scens = ["S2"] if args.quick else args.scenarios.split(",")
    sems = args.semantics.split(",")
    seeds = list(range(1 if args.quick else args.seeds))
    args.out.mkdir(parents=True, exist_ok=True)
    store = Store(args.out / "results.jsonl")
    if not args.report:
        for scen in scens:
            for sem in sems:
                for city in cities:
                    print(f"{city} {scen} {sem}", flush=True)
                    run_cell(store, args.out, city, scen, sem, seeds)
                    if not (args.quick or args.no_transfer):
                        run_transfer(store, args.out, city, scen, sem, scens)
    report(store, cities, scens, sems)


if __name__ == "__main__":
    main()
