"""What the benchmarks that time or score whole processes share: the installed `modevolve` run
as a user types it, and the 95% interval of a mean over test instances. Imported by the scripts
beside it (`python benchmarks/bench_*.py` puts this folder on the path)."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from statistics import fmean, stdev
from typing import Any

#: The console script of the Python running the benchmark (the project's environment).
SCRIPT = str(Path(sys.executable).with_name("modevolve"))
ENV = {**os.environ, "COLUMNS": "120"}


def run_cli(*args: str) -> None:
    """One `modevolve ARGS` process; a failure stops the benchmark with its output."""
    subprocess.run([SCRIPT, *args], check=True, capture_output=True, text=True, env=ENV)


def simulate_json(out: Path, *args: str) -> dict[str, Any]:
    """One `modevolve simulate ARGS --json OUT` process and its summary."""
    run_cli("simulate", *args, "--json", str(out))
    summary: dict[str, Any] = json.loads(out.read_text())
    return summary


def mean_interval(xs: list[float]) -> tuple[float, float]:
    """Mean and half-width of its 95% Student-t interval (NaN with fewer than 2 values)."""
    from scipy.stats import t as student

    if len(xs) < 2:
        return fmean(xs), math.nan
    return fmean(xs), float(student.ppf(0.975, len(xs) - 1)) * stdev(xs) / math.sqrt(len(xs))
