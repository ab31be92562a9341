"""Benchmark level-2 sequencing (eq:2nd): exact time by n, local-search time and gap, pool speed-up.

Run by hand: `.venv/bin/python benchmarks/bench_sequencing.py [--reps 10] [--max-n 15]`.
Instances: the NYC 19-zone matrix (travel times 245-1511 s), random start zone, t0 in [0, 600),
origins/destinations uniform over zones, request times uniform in [0, 1200).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from modevolve.cities import load_city
from modevolve.dispatch.sequencing import (
    DEFAULT_EXACT_LIMIT,
    SequenceJob,
    estimate_work,
    sequence_exact,
    sequence_local_search,
    sequence_many,
)


def make_job(rng: np.random.Generator, n: int, zones: int) -> SequenceJob:
    return SequenceJob(
        int(rng.integers(0, zones)),
        int(rng.integers(0, 600)),
        tuple(rng.integers(0, zones, n).tolist()),
        tuple(rng.integers(0, zones, n).tolist()),
        tuple(rng.integers(0, 1200, n).tolist()),
    )


def timed(fn, *args, clock=time.process_time, **kwargs):
    """(result, seconds); CPU time of this process by default (robust to a busy machine)."""
    t = clock()
    out = fn(*args, **kwargs)
    return out, clock() - t


def ms(xs: list[float]) -> str:
    return f"{1000 * statistics.median(xs):8.2f} {1000 * max(xs):8.2f}"


def bench_single(tt: np.ndarray, reps: int, max_n: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    zones = tt.shape[0]
    print("CPU ms per instance")
    print("n | exact med/max ms | bnb med ms | dp med ms | LS med/max ms | LS gap mean/max %")
    for n in range(1, max_n + 1):
        ex_t, bnb_t, dp_t, ls_t, gaps = [], [], [], [], []
        for _ in range(reps):
            j = make_job(rng, n, zones)
            args = (j.start, j.t0, j.origins, j.dests, j.requests, tt)
            ex, t = timed(sequence_exact, *args)
            ex_t.append(t)
            if n <= 8:
                bnb_t.append(timed(sequence_exact, *args, algorithm="bnb")[1])
            if 3 <= n <= 10:
                dp_t.append(timed(sequence_exact, *args, algorithm="dp")[1])
            ls, t = timed(sequence_local_search, *args)
            ls_t.append(t)
            gaps.append(100 * (ls.total_wait - ex.total_wait) / max(ex.total_wait, 1))
        bnb = f"{1000 * statistics.median(bnb_t):8.2f}" if bnb_t else "       -"
        dp = f"{1000 * statistics.median(dp_t):8.2f}" if dp_t else "       -"
        print(
            f"{n:2d} | {ms(ex_t)} | {bnb} | {dp} | {ms(ls_t)} |"
            f" {statistics.mean(gaps):6.2f} {max(gaps):6.2f}",
            flush=True,
        )
    print("local search only (no exact reference):")
    for n in (20, 30, 40):
        ls_t = []
        for _ in range(max(reps // 2, 1)):
            j = make_job(rng, n, zones)
            ls_t.append(
                timed(sequence_local_search, j.start, j.t0, j.origins, j.dests, j.requests, tt)[1]
            )
        print(f"{n:2d} | LS med/max ms {ms(ls_t)}", flush=True)


def bench_pool(tt: np.ndarray, seed: int, repeat: int = 3) -> None:
    rng = np.random.default_rng(seed)
    zones = tt.shape[0]
    batches = {
        "80 taxis x n=1-4": (
            [make_job(rng, int(rng.integers(1, 5)), zones) for _ in range(80)],
            DEFAULT_EXACT_LIMIT,
        ),
        "80 taxis x n=4-8": (
            [make_job(rng, int(rng.integers(4, 9)), zones) for _ in range(80)],
            DEFAULT_EXACT_LIMIT,
        ),
        "40 taxis x n=9-12": (
            [make_job(rng, int(rng.integers(9, 13)), zones) for _ in range(40)],
            DEFAULT_EXACT_LIMIT,
        ),
        "16 taxis x n=13-15, exact": (
            [make_job(rng, int(rng.integers(13, 16)), zones) for _ in range(16)],
            15,
        ),
        "8 taxis x n=25, local search": (
            [make_job(rng, 25, zones) for _ in range(8)],
            DEFAULT_EXACT_LIMIT,
        ),
    }
    wall = time.perf_counter
    print(
        f"wall seconds, best of {repeat}; batch | est | serial | pool(2) forced | speed-up"
        " | workers=2 (auto)"
    )
    for name, (jobs, limit) in batches.items():
        est = sum(estimate_work(len(j.origins), limit) for j in jobs)
        runs = {"serial": (1, 1.0), "pool": (2, 0.0), "auto": (2, 0.3)}
        best: dict[str, float] = {}
        results = []
        for key, (workers, min_work) in runs.items():
            times = []
            for _ in range(repeat):
                res, t = timed(
                    sequence_many,
                    jobs,
                    tt,
                    workers=workers,
                    exact_limit=limit,
                    min_pool_work_s=min_work,
                    clock=wall,
                )
                times.append(t)
            best[key] = min(times)
            results.append(res)
        assert results[0] == results[1] == results[2]
        print(
            f"{name} | {est:6.2f} | {best['serial']:7.3f} | {best['pool']:7.3f} |"
            f" {best['serial'] / best['pool']:5.2f}x | {best['auto']:7.3f}",
            flush=True,
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--max-n", type=int, default=15)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-pool", action="store_true")
    a = ap.parse_args()
    tt = load_city("nyc").tt
    off = tt[~np.eye(len(tt), dtype=bool)]
    print(f"NYC matrix {tt.shape}, off-diagonal {off.min()}-{off.max()} s; reps {a.reps}")
    bench_single(tt, a.reps, a.max_n, a.seed)
    if not a.no_pool:
        bench_pool(tt, a.seed + 1)


if __name__ == "__main__":
    main()
