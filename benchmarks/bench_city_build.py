"""Benchmark `build_city` on a synthetic NYC TLC yellow-taxi month file (run by hand, not a test).

Why: the build must stay out of core. This writes a parquet file of `--rows` trips (default 10
million, all 19 TLC columns) in chunks into a temporary folder, then builds the downtown NYC city
from it in a fresh process and reports wall time and peak resident memory (`ru_maxrss`) next to the
data's in-memory size (measured by loading the file eagerly in a third process). Each phase runs in
its own process so that one phase's memory does not hide another's.

    .venv/bin/python benchmarks/bench_city_build.py [--rows 10000000] [--keep]
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import multiprocessing as mp
import resource
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

TLC_COLUMNS = (
    "VendorID",
    "tpep_pickup_datetime",
    "tpep_dropoff_datetime",
    "passenger_count",
    "trip_distance",
    "RatecodeID",
    "store_and_fwd_flag",
    "PULocationID",
    "DOLocationID",
    "payment_type",
    "fare_amount",
    "extra",
    "mta_tax",
    "tip_amount",
    "tolls_amount",
    "improvement_surcharge",
    "total_amount",
    "congestion_surcharge",
    "Airport_fee",
)
USED = ("tpep_pickup_datetime", "tpep_dropoff_datetime", "PULocationID", "DOLocationID")
USED += ("trip_distance",)


def _rss_mb() -> float:
    """Peak resident memory of this process in MiB (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _chunk(rng: np.random.Generator, m: int, downtown: np.ndarray) -> dict[str, Any]:
    """One chunk of TLC-like trips: 30% start downtown, ~2% damaged records."""
    start = np.datetime64("2024-01-01T00:00:00", "us").astype(np.int64)
    pickup = rng.integers(start, start + 182 * 86_400 * 10**6, m)
    seconds = rng.lognormal(6.6, 0.55, m)
    km = seconds / 3600 * rng.uniform(8, 25, m)
    pu = np.where(rng.random(m) < 0.3, rng.choice(downtown, m), rng.integers(1, 266, m))
    do = np.where(rng.random(m) < 0.3, rng.choice(downtown, m), rng.integers(1, 266, m))
    bad = rng.random(m)
    seconds = np.where(bad < 0.005, -seconds, seconds)  # dropoff before pickup
    km = np.where((bad > 0.005) & (bad < 0.01), km * 100, km)  # odometer glitch: too fast
    dropoff = pickup + (seconds * 1e6).astype(np.int64)
    pu_null = bad > 0.99  # missing zone
    fare = np.round(3 + km * 1.6 + seconds / 60 * 0.5, 2)
    return {
        "VendorID": rng.integers(1, 3, m).astype(np.int32),
        "tpep_pickup_datetime": pickup,
        "tpep_dropoff_datetime": dropoff,
        "passenger_count": rng.integers(1, 5, m).astype(np.float64),
        "trip_distance": np.round(km / 1.609344, 2),
        "RatecodeID": np.ones(m),
        "store_and_fwd_flag": rng.random(m) < 0.01,
        "PULocationID": np.where(pu_null, -1, pu).astype(np.int32),
        "pu_null": pu_null,
        "DOLocationID": do.astype(np.int32),
        "payment_type": rng.integers(1, 5, m).astype(np.int64),
        "fare_amount": fare,
        "extra": np.full(m, 2.5),
        "mta_tax": np.full(m, 0.5),
        "tip_amount": np.round(fare * rng.uniform(0, 0.25, m), 2),
        "tolls_amount": np.zeros(m),
        "improvement_surcharge": np.ones(m),
        "total_amount": fare + 4,
        "congestion_surcharge": np.full(m, 2.5),
        "Airport_fee": np.zeros(m),
    }


def generate(path: str, rows: int, chunk: int) -> dict[str, float]:
    """Write `rows` trips to `path` chunk by chunk (a polars IO source streamed into the file)."""
    import polars as pl
    from polars.io.plugins import register_io_source

    from modevolve.cities import load_city

    downtown = np.array(load_city("nyc").zone_ids)
    schema = {
        "VendorID": pl.Int32,
        "tpep_pickup_datetime": pl.Datetime("us"),
        "tpep_dropoff_datetime": pl.Datetime("us"),
        "passenger_count": pl.Float64,
        "trip_distance": pl.Float64,
        "RatecodeID": pl.Float64,
        "store_and_fwd_flag": pl.String,
        "PULocationID": pl.Int32,
        "DOLocationID": pl.Int32,
        "payment_type": pl.Int64,
        **{c: pl.Float64 for c in TLC_COLUMNS[10:]},
    }

    def source(
        with_columns: list[str] | None, predicate: Any, n_rows: int | None, _batch: int | None
    ) -> Iterator[pl.DataFrame]:
        rng = np.random.default_rng(2024)
        limit = rows if n_rows is None else min(rows, n_rows)
        for k in range(0, limit, chunk):
            raw = _chunk(rng, min(chunk, limit - k), downtown)
            pu_null = raw.pop("pu_null")
            df = pl.DataFrame(raw).with_columns(
                pl.col("tpep_pickup_datetime", "tpep_dropoff_datetime").cast(pl.Datetime("us")),
                pl.when(~pl.Series(pu_null)).then(pl.col("PULocationID")).alias("PULocationID"),
                pl.when(pl.col("store_and_fwd_flag"))
                .then(pl.lit("Y"))
                .otherwise(pl.lit("N"))
                .alias("store_and_fwd_flag"),
            )
            df = df.select(list(schema))
            if predicate is not None:
                df = df.filter(predicate)
            yield df.select(with_columns) if with_columns else df

    started = time.perf_counter()
    register_io_source(source, schema=schema).sink_parquet(path)
    return {"seconds": time.perf_counter() - started, "peak_rss_mb": _rss_mb()}


def build(path: str, out: str) -> dict[str, Any]:
    """Build the downtown NYC city from `path`; time it and record this process's peak memory."""
    import polars  # noqa: F401  (imported before the baseline so it is not counted as build memory)

    from modevolve.cities.build import build_city

    baseline = _rss_mb()
    cpu = time.process_time()
    started = time.perf_counter()
    report = build_city("nyc-tlc", [path], "nyc", out, overwrite=True)
    seconds = time.perf_counter() - started
    return {
        "seconds": seconds,
        "cpu_seconds": time.process_time() - cpu,
        "baseline_rss_mb": baseline,
        "peak_rss_mb": _rss_mb(),
        "read": report.rows_read,
        "kept": report.rows_kept,
        "dropped": {k: v for k, v in report.dropped.items() if v},
        "filled": report.pairs_filled,
    }


def eager(path: str) -> dict[str, float]:
    """Load the whole file into memory (what the build avoids): its size and this process's peak."""
    import polars as pl

    df = pl.read_parquet(path)
    return {
        "all_columns_mb": df.estimated_size() / 2**20,
        "used_columns_mb": df.select(USED).estimated_size() / 2**20,
        "peak_rss_mb": _rss_mb(),
    }


def _in_fresh_process(fn: Callable[..., Any], *args: Any) -> Any:
    with cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rows", type=int, default=10_000_000)
    parser.add_argument("--chunk", type=int, default=1_000_000)
    parser.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_city_build_"))
    try:
        path = str(tmp / "yellow_tripdata_2024-synthetic.parquet")
        gen = _in_fresh_process(generate, path, args.rows, args.chunk)
        size_mb = Path(path).stat().st_size / 2**20
        print(
            f"generated {args.rows:,} rows in {gen['seconds']:.1f} s: {size_mb:.0f} MiB parquet "
            f"(generator peak RSS {gen['peak_rss_mb']:.0f} MiB)"
        )
        res = _in_fresh_process(build, path, str(tmp / "city"))
        mem = _in_fresh_process(eager, path)
        build_mb = res["peak_rss_mb"] - res["baseline_rss_mb"]
        print(
            f"build: {res['seconds']:.2f} s wall, {res['cpu_seconds']:.2f} s CPU "
            f"({res['read'] / res['seconds'] / 1e6:.1f} M rows/s); "
            f"read {res['read']:,}, kept {res['kept']:,}, filled pairs {res['filled']}"
        )
        print(f"dropped: {res['dropped']}")
        print(
            f"build peak RSS {res['peak_rss_mb']:.0f} MiB (baseline after imports "
            f"{res['baseline_rss_mb']:.0f} MiB, so {build_mb:.0f} MiB for the build)"
        )
        print(
            f"data in memory: {mem['all_columns_mb']:.0f} MiB (all 19 columns), "
            f"{mem['used_columns_mb']:.0f} MiB (the 5 used); eager read_parquet peak RSS "
            f"{mem['peak_rss_mb']:.0f} MiB"
        )
        print(
            f"build peak / in-memory data: {res['peak_rss_mb'] / mem['all_columns_mb']:.2f} "
            f"(all columns), {res['peak_rss_mb'] / mem['used_columns_mb']:.2f} (used columns)"
        )
    finally:
        if args.keep:
            print(f"kept {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
