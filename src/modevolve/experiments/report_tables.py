"""Tables of a bench report: markdown and CSV writers, number formats, and the labels and
notes the suite renderers share."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from modevolve.atomic import atomic_open
from modevolve.experiments import analysis as an
from modevolve.experiments.report_cells import SuiteCtx, unique
from modevolve.experiments.suites import RunSpec, shape_of

#: The proven bound's row in the method tables (`baselines.clairvoyant.wait_lower_bound`): a
#: row of `table*_main.csv` with this method name, never ranked.
LOWER_BOUND = "lower-bound"
LOWER_BOUND_LABEL = "Lower bound (proven: no planner waits less)"
REFERENCE_CATEGORY = "Beyond the paper"
BOUND_NOTE = (
    "The clairvoyant reference is a local search with every request known, not a bound; the "
    "lower bound row is the proven bound. Neither is ranked (bold)."
)


def md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A markdown table."""
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return out


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    """Write a CSV table (parents created); returns `path`."""
    with atomic_open(path, newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def suite_csv(
    ctx: SuiteCtx, what: str, header: Sequence[str], rows: Sequence[Sequence[Any]]
) -> Path:
    """Write the suite's table `what` as CSV with a last column `proposer` (who wrote the
    objectives: the same for every row of a suite)."""
    return write_csv(ctx.table(what), [*header, "proposer"], [[*row, ctx.proposer] for row in rows])


def fmt(x: float | None, digits: int = 2) -> str:
    """`x` with `digits` decimals, ``-`` when absent or not finite."""
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def pct(v: float | None) -> str:
    """A percentage with one decimal, ``-`` when absent."""
    return "-" if v is None else f"{v:.1f}%"


def ci_text(ci: an.Interval) -> str:
    """A paired difference with its interval, ``*`` when it excludes 0."""
    if ci.n == 0:
        return "-"
    return ci.text() + (" *" if ci.significant else "")


def problems(ctx: SuiteCtx) -> list[str]:
    """One line per (method, status, message) of the runs that did not succeed."""
    seen: dict[tuple[str, str, str], int] = {}
    for s in unique(ctx.specs):
        r = ctx.bench.results.get(s.run_id)
        if r is None:
            key = (s.method, "not run", "no result yet (run the suite)")
        elif r["status"] != "ok":
            key = (s.method, r["status"], str(r.get("error") or "").splitlines()[0][:240])
        else:
            continue
        seen[key] = seen.get(key, 0) + 1
    if not seen:
        return []
    lines = ["", "Runs without a result:", ""]
    for (method, status, msg), n in seen.items():
        lines.append(f"- `{method}`: {n} run(s) {status}: {msg}")
    return lines


def search_label(ctx: SuiteCtx) -> str:
    """The search budgets of the suite's runs, in words."""
    budgets = unique(
        (s.search.population, s.search.iterations) for s in ctx.specs if s.search is not None
    )
    return ", ".join(f"population {p} x {i} iterations" for p, i in budgets) or "-"


def comp_label(comp: str) -> str:
    """A prompt composition as the paper's Table 3 names it."""
    return {
        "sys+geo+data": "P_sys + P_geo + P_data",
        "sys+geo+model": "P_sys + P_geo + P_model",
        "sys+geo+model+restriction": "+ P_restriction",
    }.get(comp, comp)


def paper_shape(spec: RunSpec) -> str:
    """The run's scenario as the paper names its shape (``P12_C6_T600``)."""
    p, c, t = shape_of(spec.scenario)
    return f"P{p}_C{c}_T{t}"
