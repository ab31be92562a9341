"""`report_dir(DIR)`: the markdown report, CSV tables and PNG figures of a bench directory.

For every suite manifest in ``DIR/suites/`` it renders that suite's tables (mean +- standard
deviation over runs and seeds, best per column in bold, the paper's values beside ours for
Tables 1-4 and the error-rate table), paired differences against the default objective with
95% confidence intervals, and figures (heat maps, convergence, HMCR x PAR grid, temperature
landscape, wait distributions, fleet state). Runs that are missing or failed are reported as
such. `report_any(DIR)` also handles an evolution run directory.

The pieces: `report_cells` (aggregation), `report_tables` (markdown and CSV), `report_figures`
(figure data) and `report_suites` (one renderer per suite kind).
"""

from __future__ import annotations

from pathlib import Path

from modevolve.atomic import write_text_atomic
from modevolve.errors import ModevolveError
from modevolve.evolve.report import report_evolution
from modevolve.evolve.rundir import RunDir
from modevolve.experiments import analysis as an
from modevolve.experiments.benchdir import Bench, BenchDir, load_bench
from modevolve.experiments.report_cells import SuiteCtx, unique
from modevolve.experiments.report_suites import RENDERERS
from modevolve.experiments.suites import RunSpec

STATS_NOTE = (
    "Cells: mean +- sample standard deviation over runs (repetitions of a search) and, where "
    "a suite has them, scenario seeds; **bold** is the lowest mean of a column. Paired "
    "differences (min, method minus the default objective on the same scenario): per "
    "passenger, pooled over the method's runs, with a 95% percentile bootstrap interval "
    f"({an.BOOTSTRAP_RESAMPLES} resamples, seed {an.BOOTSTRAP_SEED}); the `all` column and "
    "per-seed comparisons use the mean of per-scenario differences with a 95% Student-t "
    "interval. An interval that excludes 0 is marked with `*`."
)


def report_dir(root: str | Path) -> Path:
    """Write `report.md`, `tables/*.csv` and `figures/*.png` for a bench directory."""
    b = load_bench(root)
    if not b.manifests:
        raise ModevolveError(f"{b.root}: no suites/*.json (run `modevolve bench SUITE --out DIR`)")
    statuses: dict[str, int] = {}
    for r in b.results.values():
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    compute = sum(float(r.get("timing", {}).get("run_s", 0.0)) for r in b.results.values())
    lines = [
        "# modevolve bench report",
        "",
        f"Directory `{b.root}`: {len(b.results)} run results ("
        + ", ".join(f"{k} {v}" for k, v in sorted(statuses.items()))
        + f"), {compute / 60:.1f} min of compute in the runs.",
        "",
        STATS_NOTE,
        "",
    ]
    for m in b.manifests:
        specs = [RunSpec.from_dict(r) for r in m["runs"]]
        ctx = SuiteCtx(b, m, specs)
        done = sum(1 for s in unique(specs) if b.ok(s) is not None)
        lines += [
            f"## {m['title']}" + (" (quick)" if m.get("quick") else ""),
            "",
            f"Suite `{m['suite']}` v{m['version']}: {m['description']}"
            + (f" Quick budget: {m['quick_note']}" if m.get("quick") else ""),
            f"Proposer for ours: `{m.get('proposer')}`. {done}/{len(unique(specs))} runs done.",
            "",
        ]
        renderer = RENDERERS.get(m["kind"])
        if renderer is None or not specs:
            lines += [f"(no renderer for suite kind {m['kind']!r})", ""]
            continue
        lines += renderer(ctx)
    out = b.dir.report_md
    write_text_atomic(out, "\n".join(lines) + "\n")
    return out


def is_bench_dir(path: Path) -> bool:
    """`path` holds at least one suite manifest."""
    return BenchDir(path).is_bench()


def is_evolution_dir(path: Path) -> bool:
    """`path` is a finished evolution run directory."""
    return RunDir(path).is_finished()


def report_any(path: str | Path) -> Path:
    """Report a bench directory (`report_dir`) or an evolution run directory
    (`modevolve.evolve.report.report_evolution`); returns the written report.md."""
    p = Path(path)
    if is_bench_dir(p):
        return report_dir(p)
    if is_evolution_dir(p):
        return report_evolution(p)
    raise ModevolveError(
        f"{p}: neither a bench directory (suites/*.json) nor a finished evolution run directory "
        "(config.json, summary.json, convergence.csv)"
    )


__all__ = [
    "RENDERERS",
    "STATS_NOTE",
    "Bench",
    "is_bench_dir",
    "is_evolution_dir",
    "load_bench",
    "report_any",
    "report_dir",
]
