"""Aggregation of a bench report: the suite being reported, table cells (mean +- sd over
runs), the best cell per column, run groups and last-generation values of searches."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from modevolve.experiments import analysis as an
from modevolve.experiments.benchdir import Bench
from modevolve.experiments.suites import RunSpec

T = TypeVar("T")
R = TypeVar("R")
C = TypeVar("C")


@dataclass
class SuiteCtx:
    """One suite being reported: the loaded bench, the suite's manifest and its runs."""

    bench: Bench
    manifest: dict[str, Any]
    specs: list[RunSpec]

    @property
    def name(self) -> str:
        """The manifest's name (``<suite>`` or ``<suite>-quick``): its files' prefix."""
        return str(self.manifest["suite"]) + ("-quick" if self.manifest.get("quick") else "")

    def figure(self, what: str) -> Path:
        return self.bench.dir.figure_file(self.name, what)

    def table(self, what: str) -> Path:
        return self.bench.dir.table_file(self.name, what)

    def rel(self, path: Path) -> str:
        return self.bench.dir.rel(path)

    @property
    def proposer(self) -> str:
        """Who wrote the suite's objectives and priority functions (``offline``: no LLM)."""
        return str(self.manifest.get("proposer") or "offline")

    def titled(self, title: str) -> str:
        """A figure title that names the proposer (``... (offline proposer)``)."""
        return f"{title} ({self.proposer} proposer)"


def unique(items: Iterable[T]) -> list[T]:
    """`items` without repeats, in first-seen order."""
    return list(dict.fromkeys(items))


def mean_wait(r: dict[str, Any]) -> float:
    """A result's mean passenger wait (min)."""
    return float(r["metrics"]["mean_wait_min"])


@dataclass
class Cell:
    """A table cell: the values of its successful runs, or why it has none."""

    values: list[float]
    status: str  # ok, missing, error, not run

    @property
    def mean(self) -> float:
        return an.mean_std(self.values)[0] if self.values else math.nan

    def text(self, bold: bool = False, digits: int = 2) -> str:
        """``mean +- sd`` (just the mean for one value), else the status in italics."""
        if not self.values:
            return "-" if self.status == "-" else f"_{self.status}_"
        m, s, n = an.mean_std(self.values)
        t = f"{m:.{digits}f} +- {s:.{digits}f}" if n > 1 else f"{m:.{digits}f}"
        return f"**{t}**" if bold else t


def cell(
    b: Bench, specs: Sequence[RunSpec], value: Callable[[dict[str, Any]], float] = mean_wait
) -> Cell:
    """The cell of `specs`: `value` of each successful run; without one, the worst status."""
    if not specs:
        return Cell([], "-")
    values, statuses = [], []
    for s in specs:
        r = b.results.get(s.run_id)
        statuses.append(r["status"] if r else "not run")
        if r is not None and r["status"] == "ok":
            v = value(r)
            if v is not None and math.isfinite(v):
                values.append(float(v))
    if values:
        return Cell(values, "ok")
    for st in ("error", "missing", "not run"):
        if st in statuses:
            return Cell([], st)
    return Cell([], "not run")


def bold_best(cells: Sequence[Cell]) -> list[bool]:
    """Which cells hold the lowest mean."""
    means = [c.mean if c.values else math.inf for c in cells]
    best = min(means, default=math.inf)
    return [math.isfinite(best) and m == best for m in means]


def best_per_column(
    cells: Mapping[tuple[R, C], Cell], rows: Sequence[R], cols: Sequence[C]
) -> dict[C, dict[R, bool]]:
    """Per column, which rows hold its lowest mean (shown in bold)."""
    return {c: dict(zip(rows, bold_best([cells[r, c] for r in rows]), strict=True)) for c in cols}


def by_row_and_scenario(
    specs: Sequence[RunSpec],
    rows: Sequence[R],
    scenarios: Sequence[str],
    row_of: Callable[[RunSpec], object],
) -> dict[tuple[R, str], list[RunSpec]]:
    """The runs of each (row, scenario) cell; `row_of` gives a run's row."""
    return {
        (r, sc): [s for s in specs if row_of(s) == r and s.scenario == sc]
        for r in rows
        for sc in scenarios
    }


def first_ok(b: Bench, specs: Sequence[RunSpec]) -> RunSpec | None:
    """The lowest-numbered run of `specs` that succeeded and has records."""
    for s in sorted(specs, key=lambda x: x.run):
        if b.ok(s) is not None and b.records(s) is not None:
            return s
    return None


def final_wait(r: dict[str, Any], key: str) -> float:
    """Mean wait (min) at a search's last generation: of its best individual (`key` ``best``)
    or of the population mean (``mean``); NaN without convergence rows."""
    conv = r.get("convergence") or []
    if not conv:
        return math.nan
    last = conv[-1]
    if key == "best":
        return float(last["best_mean_wait_min"])
    n = float(r["metrics"]["n_requests"]) or 1.0
    return float(last["mean_fitness"]) / n / 60.0
