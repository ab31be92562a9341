"""A city's day at scale: NYC and Chicago `DAY_P150000_C4000`, online, decisions every 30 s.

Each run is a fresh `modevolve simulate --json` process (the installed console script), so its
wall time is the whole process: start-up, generating the day, every decision, the invariant check
and writing the summary. Objectives: the default, first-job-wait and an evolved code objective
(`evolved`, `EVOLVED`). Printed per city and objective: wall time, CPU time (user + system of
the process: the machine is shared, see the load average printed beside each row), decisions
per second of it, p50 / p99 / max wall time of one decision (planner included, from the
summary), the process's peak resident memory, mean and p90 wait, against the goals of issue 23
(a day within 60 s, p99 decision within 100 ms, max within 1 s, peak memory within 1 GB; they
are for the full day on a 2-core machine). `--requests/--taxis` make the day smaller; `--hours H`
simulates only the first H hours of that day (its requests in them, `--horizon`); `--timeout S`
stops a run after S seconds (reported as such); `--rounds N` runs every objective N times,
interleaved, and gives each code objective's ratio to the default per round (a pair run in
turn) and as their median. Run by hand:
`python benchmarks/bench_city_day.py [--requests 20000 --taxis 400] [--hours 6] [--rounds 3]`.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from modevolve.dispatch.objectives import MANUAL_OBJECTIVE_CODE

#: The evolved code objective of the table (`evolved`): the offline search's best on NYC S9
#: (objective code in the paper's format; weights 13 c1 + 44 late + 8.5 first-job wait + 8600
#: c4), proven zone-separable by `objective_code.chain_proof`, so level 1 evaluates its
#: recorded expression tree on each step's zone tables (`objective_code.pair_terms`, checked
#: against the compiler on its first step). `code-default` is the built-in default written
#: as objective code (`MANUAL_OBJECTIVE_CODE`): the same steps as `default`, so the two rows
#: compare only what compiling code costs beside the built-in.
EVOLVED = Path(__file__).parent / "data" / "offline_best_nyc_s9.txt"

#: Goals of issue 23 for a full day (whole process, this machine).
GOALS = {"wall_s": 60.0, "decision_p99_s": 0.1, "decision_max_s": 1.0, "peak_rss_mb": 1024.0}


def _script() -> str:
    """The `modevolve` console script of this interpreter's environment."""
    cand = Path(sys.executable).with_name("modevolve")
    if not cand.exists():
        raise SystemExit(f"no console script at {cand}; pip install -e . first")
    return str(cand)


def run_day(
    city: str, objective: str, args: argparse.Namespace, cwd: str, mv: str
) -> dict[str, Any] | None:
    """One day as a fresh process; its summary plus the measured whole-process wall time, or
    `failed` (the last line of its error, the wall time until then); None: it ran past
    `--timeout` and was stopped."""
    out = Path(cwd) / f"{city}-{objective}.json"
    cmd = [
        mv, "simulate", "--city", city, "--scenario", f"DAY_P{args.requests}_C{args.taxis}",
        "--semantics", "online", "--interval", str(args.interval),
        "--objective", objective_arg(objective, cwd),
        "--seed", str(args.seed), "--json", str(out),
    ]  # fmt: skip
    if args.hours < 24:
        cmd += ["--horizon", str(args.hours * 3600)]
    env = {**os.environ, "COLUMNS": "100"}
    cpu0 = _children_cpu()
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, cwd=cwd, env=env, check=False, timeout=args.timeout
        )
    except subprocess.TimeoutExpired:
        return None
    wall = time.perf_counter() - t0
    cpu = _children_cpu() - cpu0
    if proc.returncode != 0:
        lines = [s for s in proc.stderr.splitlines() if s and not s.startswith("simulating: ")]
        why = lines[-1] if lines else f"exit {proc.returncode}"
        return {"city": city, "objective": objective, "process_wall_s": wall, "failed": why}
    summary: dict[str, Any] = json.loads(out.read_text())
    return {"city": city, "objective": objective, "process_wall_s": wall, "cpu_s": cpu, **summary}


def objective_arg(objective: str, cwd: str) -> str:
    """What `--objective` gets for a row's objective name."""
    if objective == "evolved":
        return str(EVOLVED)
    if objective == "code-default":
        path = Path(cwd) / "code_default.txt"
        path.write_text(MANUAL_OBJECTIVE_CODE["default"])
        return str(path)
    return objective


def ratios(rows: list[dict[str, Any]]) -> list[str]:
    """Per city, each code objective's CPU time over the built-in default's (goal <= 1.3), in
    each round (the two runs of a round are a pair: this machine's speed drifts) and, over
    several rounds, their median."""
    out = []
    for city in dict.fromkeys(r["city"] for r in rows):
        done = [r for r in rows if r["city"] == city and "failed" not in r]
        for name in ("evolved", "code-default"):
            per_round = []
            for k in sorted({r["round"] for r in done}):
                by = {r["objective"]: r for r in done if r["round"] == k}
                if name in by and "default" in by:
                    per_round.append(by[name]["cpu_s"] / by["default"]["cpu_s"])
            if not per_round:
                continue
            each = ", ".join(f"{x:.2f}x" for x in per_round)
            out.append(
                f"{city}: {name} / default CPU {statistics.median(per_round):.2f}x"
                + (f" (median of {len(per_round)} rounds: {each})" if len(per_round) > 1 else "")
                + " (goal <= 1.3x)"
            )
    return out


def _children_cpu() -> float:
    """User + system CPU seconds of the finished child processes (the machine is shared: CPU
    time says what a run costs whatever else runs beside it)."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _mark(value: float, key: str) -> str:
    return "" if value <= GOALS[key] else " (over)"


def report(row: dict[str, Any]) -> str:
    """One line of the table."""
    wall, n = row["process_wall_s"], row["n_decisions"]
    cells = [
        f"{row['city']:8} {row['objective']:15} {row['n_requests']:>7} {row['n_vehicles']:>5}",
        f"{wall:7.1f}{_mark(wall, 'wall_s')} {row['cpu_s']:6.1f}",
        f"{n:>5} {n / wall:7.1f}",
        f"{1000 * row['decision_p50_s']:6.1f} {1000 * row['decision_p99_s']:6.1f}"
        f"{_mark(row['decision_p99_s'], 'decision_p99_s')}",
        f"{1000 * row['decision_max_s']:7.1f}{_mark(row['decision_max_s'], 'decision_max_s')}",
        f"{row['peak_rss_mb']:6.0f}{_mark(row['peak_rss_mb'], 'peak_rss_mb')}",
        f"{row['mean_wait_min']:6.2f} {row['p90_wait_s'] / 60:6.2f}",
        f"{1000 * wall / max(row['n_requests'], 1):6.3f}",
    ]
    return " ".join(cells)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=150_000, help="requests in the day")
    parser.add_argument("--taxis", type=int, default=4_000, help="taxis")
    parser.add_argument("--hours", type=int, default=24, help="simulate the first H hours only")
    parser.add_argument("--interval", type=int, default=30, help="decision interval (s)")
    parser.add_argument("--seed", type=int, default=0, help="scenario seed")
    parser.add_argument("--cities", default="nyc,chicago", help="comma-separated cities")
    parser.add_argument(
        "--objectives",
        default="default,first-job-wait,evolved",
        help="comma-separated objectives (`evolved`: the code objective in EVOLVED; "
        "`code-default`: the default objective as objective code)",
    )
    parser.add_argument(
        "--rounds",
        type=int,
        default=1,
        help="run every objective this many times, interleaved (round r starts r objectives "
        "later), and give each ratio to the default per round and as their median",
    )
    parser.add_argument("--timeout", type=float, help="stop a run after this many seconds")
    parser.add_argument("--out", type=Path, help="also write the rows as JSON here")
    args = parser.parse_args()
    if not 1 <= args.hours <= 24:
        raise SystemExit("--hours must be 1 to 24")
    if args.rounds < 1:
        raise SystemExit("--rounds must be at least 1")
    mv = _script()
    print(
        f"DAY_P{args.requests}_C{args.taxis}, first {args.hours} h, online, decisions every "
        f"{args.interval} s; each run a fresh `modevolve simulate` process"
    )
    print(
        f"{'city':8} {'objective':15} {'reqs':>7} {'taxis':>5} {'wall_s':>7} {'cpu_s':>6} "
        f"{'decs':>5} {'decs/s':>7} {'p50_ms':>6} {'p99_ms':>6} {'max_ms':>7} {'RSS_MB':>6} "
        f"{'mean_m':>6} {'p90_m':>6} {'ms/req':>6}"
    )
    rows = []
    with tempfile.TemporaryDirectory() as cwd:
        objectives = args.objectives.split(",")
        for city in args.cities.split(","):
            for k in range(args.rounds):
                shift = k % len(objectives)  # no objective always runs last
                for objective in objectives[shift:] + objectives[:shift]:
                    row = run_day(city, objective, args, cwd, mv)
                    if row is None:
                        print(f"{city:8} {objective:15} did not finish in {args.timeout:.0f} s")
                        continue
                    row["round"] = k
                    rows.append(row)
                    if "failed" in row:
                        wall = row["process_wall_s"]
                        print(f"{city:8} {objective:15} failed after {wall:.0f} s: {row['failed']}")
                        continue
                    print(report(row), f" load {os.getloadavg()[0]:.1f}", flush=True)
    for line in ratios(rows):
        print(line)
    print(
        "goals (issue 23, a full day of >= 150,000 requests and 4,000 taxis): wall <= 60 s, "
        "p99 decision <= 100 ms, max <= 1 s, peak memory <= 1 GB; (over) marks a miss"
    )
    if args.out:
        args.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
