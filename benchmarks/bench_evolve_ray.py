"""`evolve --executor ray` on 1 and 2 workers, on a day window: the speed-up and the same best.

Issue 23's goal: with 2 workers the evolution takes at most 0.6x the 1-worker time on a
day-window instance, and its best is the one local processes find. Each run is a fresh
`modevolve evolve` process (the installed console script) that starts its own local Ray
instance with `--workers N` CPUs, so its wall time includes Ray's start-up. The fitness is the
mean over `--train-seeds` instances of the window (`DAY_..._H08-09_S`: the morning peak hour of
a day, taxis spread by demand), which is what the workers share out; a harmony-search iteration
evaluates one candidate, so the speed-up comes from its training instances. `--local` adds the
same runs on local processes. Printed: wall time per run, the ratio 2 workers / 1 worker
measured in this run, the load average beside each run (the machine may be shared), and
whether every run returned the same best (individual, fitness, code). Pause the machine's other
jobs first (`kill -STOP`): with Linux's autogroup scheduling `nice` does not hold back a job
started from another session, and the two workers then share one core. Run by hand:
`python benchmarks/bench_evolve_ray.py [--scenario DAY_P50000_C1000_H08-09_S] [--local]`.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from cli_runs import ENV, SCRIPT

#: Issue 23's goal: 2 workers at most this fraction of the 1-worker time.
GOAL_RATIO = 0.6


def run_evolve(args: argparse.Namespace, executor: str, workers: int, tmp: Path) -> dict[str, Any]:
    """One evolution as a fresh process; its wall time, load average and best."""
    run_dir = tmp / f"{executor}-{workers}"
    cmd = [
        SCRIPT, "evolve", "--proposer", "offline", "--city", args.city,
        "--scenario", args.scenario, "--semantics", "online",
        "--population", str(args.population), "--iterations", str(args.iterations),
        "--train-seeds", args.train_seeds, "--seed", str(args.seed),
        "--executor", executor, "--workers", str(workers),
        "--run-dir", str(run_dir), "--json", str(run_dir / "summary_cli.json"),
    ]  # fmt: skip
    env = {**ENV, "MODEVOLVE_CACHE": str(tmp / "cache")}
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["?"])[-1]
        raise SystemExit(f"{executor} x{workers} failed (exit {proc.returncode}): {tail}")
    s = json.loads((run_dir / "summary_cli.json").read_text())
    best = (s["best_individual"], s["best_fitness"], Path(s["best_objective_file"]).read_text())
    return {"wall_s": wall, "load": load, "best": best, "evaluations": s["evaluations"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--city", default="nyc")
    ap.add_argument("--scenario", default="DAY_P50000_C1000_H08-09_S")
    ap.add_argument("--population", type=int, default=4)
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--train-seeds", default="0-3")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--local", action="store_true", help="also time local processes")
    args = ap.parse_args(argv)
    if importlib.util.find_spec("ray") is None:
        raise SystemExit("ray is not installed: pip install 'modevolve[ray]'")
    print(
        f"evolve --executor ray on {args.city} {args.scenario}, population {args.population}, "
        f"{args.iterations} iterations, training seeds {args.train_seeds}, {os.cpu_count()} CPUs"
    )
    runs: dict[tuple[str, int], dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-evolve-ray-") as d:
        for executor in ("ray", "local") if args.local else ("ray",):
            for workers in (1, 2):
                r = run_evolve(args, executor, workers, Path(d))
                runs[executor, workers] = r
                print(
                    f"  {executor:5s} x{workers}: {r['wall_s']:7.1f} s wall, "
                    f"{r['evaluations']} evaluations, load {r['load']:.2f} at start"
                )
    for executor in sorted({e for e, _ in runs}):
        ratio = runs[executor, 2]["wall_s"] / runs[executor, 1]["wall_s"]
        verdict = "met" if ratio <= GOAL_RATIO else "missed"
        print(f"{executor}: 2 workers / 1 worker = {ratio:.2f} (goal <= {GOAL_RATIO}: {verdict})")
    same = len({r["best"] for r in runs.values()}) == 1
    print(f"same best in every run: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
