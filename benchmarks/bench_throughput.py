"""Our own speed: evaluations per minute, where an evaluation's time goes, LLM-latency overlap,
and the scaling of `modevolve bench` with workers (by hand: run this file).

1. For S1..S9, one evolution-style evaluation (the two-level dispatcher with a W1 objective from
   the offline proposer at every decision step): evaluations per minute and the share of its
   wall time in level 1 (prompt, checking, MILP; the proposer's own time excluded), level 2
   (sequencing), the rest of the simulation, and the proposer (0 for the offline one).
2. The same evaluations with a fake LLM (the offline proposer behind a fixed latency per query)
   evaluated serially and with threads: how much of the waiting for the model the thread
   executor hides.
3. `run_suite("table1", quick=True)` with 1 and 2 worker processes (fresh directories).
4. Whole offline evolutions of NYC and Chicago S9 at the paper's defaults (5 x 10, seed 0,
   2 worker processes): the structural level 1 (vectorised compile, routes) against the literal
   compile emulated in the same run (every objective interpreted term by term and sent to the
   HiGHS MILP with the paper's 10 s limit, as level 1 did before the canonical form), and
   whether both find the same best objective (ties between equal optima may make them differ).

    .venv/bin/python benchmarks/bench_throughput.py [--city nyc] [--latency 0.5] [--json F]
"""

from __future__ import annotations

import argparse
import functools
import json
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from modevolve.evolve import EvolveSettings, LocalExecutor, StepPlan
from modevolve.evolve.evaluate import StepPlanner, Task, evaluate
from modevolve.experiments.runner import run_suite
from modevolve.proposers import OfflineProposer, Proposal, ProposalRequest
from modevolve.scenarios import SUITE, suite_scenario
from modevolve.sim import SimSettings, decision_times, simulate


class TimedProposer:
    """The offline proposer, optionally behind a fixed latency (a stand-in for an LLM)."""

    name = "timed"

    def __init__(self, latency_s: float = 0.0, seed: int = 0) -> None:
        self.inner = OfflineProposer(seed)
        self.latency_s = latency_s
        self.label = f"fake LLM ({latency_s:.2f} s per query)" if latency_s else self.inner.label
        self.spent_s = 0.0
        self.queries = 0
        self._lock = threading.Lock()

    def propose(self, req: ProposalRequest) -> Proposal:
        t0 = time.perf_counter()
        if self.latency_s:
            time.sleep(self.latency_s)
        out = self.inner.propose(req)
        with self._lock:
            self.spent_s += time.perf_counter() - t0
            self.queries += 1
        return out


def _task(scenario, settings: EvolveSettings, ind: int = 0) -> Task:
    n = len(decision_times(scenario, SimSettings(settings.semantics, settings.interval)))
    return Task(ind, 0, tuple(StepPlan("W1") for _ in range(n)), {})


def one_evaluation(scenario, settings: EvolveSettings, repeat: int) -> dict[str, float]:
    """The fastest of `repeat` evaluations, split into level 1, level 2, simulation, proposer."""
    best: dict[str, float] | None = None
    for _ in range(repeat):
        prop = TimedProposer()
        planner = StepPlanner(_task(scenario, settings), prop, settings, len(scenario.requests))
        t0 = time.perf_counter()
        res = simulate(scenario, planner, settings.semantics)
        wall = time.perf_counter() - t0
        m = res.metrics
        row = {
            "wall_s": wall,
            "proposer_s": prop.spent_s,
            "level1_s": float(m.get("level1_s", 0.0)),  # the proposer is asked before level 1
            "level2_s": float(m.get("level2_s", 0.0)),
            "queries": prop.queries,
        }
        row["sim_s"] = wall - row["level1_s"] - row["level2_s"] - row["proposer_s"]
        if best is None or wall < best["wall_s"]:
            best = row
    assert best is not None
    return best


def overlap(scenario, settings: EvolveSettings, latency: float, n: int) -> dict[str, float]:
    """n evaluations with a fake LLM: serial vs n threads."""
    out: dict[str, float] = {}
    for kind in ("serial", "thread"):
        prop = TimedProposer(latency)
        ex = LocalExecutor(kind, 1 if kind == "serial" else n)
        items = [(scenario, _task(scenario, settings, i), prop, settings) for i in range(n)]
        t0 = time.perf_counter()
        try:
            list(ex.map_unordered(evaluate, items))
        finally:
            ex.close()
        out[f"{kind}_wall_s"] = time.perf_counter() - t0
        out["queries"] = prop.queries
        out["llm_wait_s"] = prop.queries * latency
    return out


def scaling(workers: tuple[int, ...] = (1, 2)) -> dict[int, dict[str, Any]]:
    out = {}
    for w in workers:
        with tempfile.TemporaryDirectory() as d:
            ex = LocalExecutor("process", w)
            t0 = time.perf_counter()
            try:
                o = run_suite("table1", Path(d), ex, quick=True, progress=False)
            finally:
                ex.close()
            out[w] = {"wall_s": time.perf_counter() - t0, "runs": len(o.executed)}
    return out


def evolve_once(city: str, literal: bool) -> dict[str, Any]:
    """One offline evolution of S9 (fresh directory); `literal` emulates the old level 1."""
    import modevolve.dispatch.code_objective as code_objective
    import modevolve.dispatch.two_level as two_level
    from modevolve.dispatch.assignment import AssignmentSettings
    from modevolve.evolve import evolve
    from modevolve.objective_code.vectorize import NotVectorizable

    def no_vectorize(program, problem):
        raise NotVectorizable("literal compile (benchmark baseline)")

    saved = code_objective.vectorize, two_level.AssignmentSettings
    if literal:
        code_objective.vectorize = no_vectorize
        two_level.AssignmentSettings = functools.partial(  # type: ignore[misc]
            AssignmentSettings, method="milp", time_limit=10.0
        )
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = evolve(
                suite_scenario(city, "S9"),
                OfflineProposer(0),
                EvolveSettings(seed=0, workers=2),
                Path(tmp) / "run",
            )
            wall = time.perf_counter() - t0
            objective = (Path(tmp) / "run" / "best" / "objective.txt").read_text()
    finally:
        code_objective.vectorize, two_level.AssignmentSettings = saved
    return {"wall_s": wall, "best_min": res.best.mean_wait_min, "objective": objective}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--city", default="nyc")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--latency", type=float, default=0.5, help="fake LLM seconds per query")
    ap.add_argument("--overlap-scenario", default="S5")
    ap.add_argument("--no-scaling", action="store_true")
    ap.add_argument("--no-evolve", action="store_true", help="skip part 4")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    settings = EvolveSettings(seed=0)
    report: dict[str, Any] = {"city": args.city, "evaluations": {}}
    print(f"1. one evaluation (two-level + offline-proposer objectives), {args.city}")
    head = ("scenario", "evals/min", "wall_s", "level1", "level2", "sim", "proposer")
    print("{:20} {:>9} {:>7} {:>7} {:>7} {:>7} {:>8}".format(*head))
    for key, (p, c, t) in SUITE.items():
        r = one_evaluation(suite_scenario(args.city, key), settings, args.repeat)
        report["evaluations"][key] = r
        w = r["wall_s"]
        shares = [100 * r[k] / w for k in ("level1_s", "level2_s", "sim_s", "proposer_s")]
        name = f"{key} P{p}_C{c}_T{t}"
        print(f"{name:20} {60 / w:9.1f} {w:7.2f} " + " ".join(f"{s:6.1f}%" for s in shares))
    sc = suite_scenario(args.city, args.overlap_scenario)
    o = overlap(sc, settings, args.latency, 4)
    report["overlap"] = o
    print(
        f"\n2. 4 evaluations of {args.overlap_scenario} with a fake LLM ({args.latency} s/query, "
        f"{o['queries']} queries = {o['llm_wait_s']:.1f} s of waiting): serial "
        f"{o['serial_wall_s']:.1f} s, 4 threads {o['thread_wall_s']:.1f} s "
        f"(x{o['serial_wall_s'] / o['thread_wall_s']:.2f}); LLM wait share serial "
        f"{100 * o['llm_wait_s'] / o['serial_wall_s']:.0f}%"
    )
    if not args.no_scaling:
        s = scaling()
        report["scaling"] = s
        print(
            f"\n3. bench table1 --quick ({s[1]['runs']} runs): 1 worker {s[1]['wall_s']:.1f} s, "
            f"2 workers {s[2]['wall_s']:.1f} s (x{s[1]['wall_s'] / s[2]['wall_s']:.2f})"
        )
    if not args.no_evolve:
        print("\n4. offline evolution, S9, paper defaults (5 x 10), 2 workers")
        print(f"{'city':8} {'literal_s':>9} {'routes_s':>8} {'speed-up':>8}  same best objective")
        report["evolve"] = {}
        for city in ("nyc", "chicago"):
            lit, fast = evolve_once(city, literal=True), evolve_once(city, literal=False)
            report["evolve"][city] = {"literal": lit, "routes": fast}
            same = lit["objective"] == fast["objective"]
            print(
                f"{city:8} {lit['wall_s']:9.1f} {fast['wall_s']:8.1f} "
                f"{lit['wall_s'] / fast['wall_s']:8.1f}  {same} (best mean wait "
                f"{lit['best_min']:.2f} / {fast['best_min']:.2f} min)"
            )
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
