"""`report_dir(DIR)`: the markdown report, CSV tables and PNG figures of a bench directory.

For every suite manifest in ``DIR/suites/`` it renders that suite's tables (mean +- standard
deviation over runs and seeds, best per column in bold, the paper's values beside ours for
Tables 1-4 and the error-rate table), paired differences against the default objective with
95% confidence intervals, and figures (heat maps, convergence, HMCR x PAR grid, temperature
landscape, wait distributions, fleet state). Runs that are missing or failed are reported as
such. `report_any(DIR)` also handles an evolution run directory.
"""

from __future__ import annotations

import csv
import json
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from modevolve.errors import ModevolveError
from modevolve.experiments import analysis as an
from modevolve.experiments import figures as fg
from modevolve.experiments import paper_values as pv
from modevolve.experiments.methods import method_info
from modevolve.experiments.suites import SUITES, RunSpec

log = logging.getLogger(__name__)
#: Heat-map columns: later pickup slots are gathered into the last one ("11+").
HEATMAP_MAX_SLOTS = 12

STATS_NOTE = (
    "Cells: mean +- sample standard deviation over runs (repetitions of a search) and, where "
    "a suite has them, scenario seeds; **bold** is the lowest mean of a column. Paired "
    "differences (min, method minus the default objective on the same scenario): per "
    "passenger, pooled over the method's runs, with a 95% percentile bootstrap interval "
    f"({an.BOOTSTRAP_RESAMPLES} resamples, seed {an.BOOTSTRAP_SEED}); the `all` column and "
    "per-seed comparisons use the mean of per-scenario differences with a 95% Student-t "
    "interval. An interval that excludes 0 is marked with `*`."
)


@dataclass
class Bench:
    """A bench directory's manifests and run results (records read on demand)."""

    root: Path
    manifests: list[dict[str, Any]]
    results: dict[str, dict[str, Any]]
    _records: dict[str, an.Records | None] = field(default_factory=dict)

    def ok(self, spec: RunSpec) -> dict[str, Any] | None:
        r = self.results.get(spec.run_id)
        return r if r is not None and r.get("status") == "ok" else None

    def records(self, spec: RunSpec) -> an.Records | None:
        if spec.run_id not in self._records:
            r = self.ok(spec)
            path = self.root / r["files"]["records"] if r and "records" in r["files"] else None
            self._records[spec.run_id] = an.read_records(path) if path and path.is_file() else None
        return self._records[spec.run_id]

    def events(self, spec: RunSpec) -> list[tuple[int, str, int, int, int]] | None:
        r = self.ok(spec)
        if r is None or "events" not in r.get("files", {}):
            return None
        path = self.root / r["files"]["events"]
        return an.read_events(path) if path.is_file() else None


def load_bench(root: str | Path) -> Bench:
    root = Path(root)
    order = {name: k for k, name in enumerate(SUITES)}
    manifests = []
    for path in sorted((root / "suites").glob("*.json")):
        try:
            manifests.append(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError):
            log.warning("ignoring unreadable manifest %s", path)
    manifests.sort(key=lambda m: (order.get(m.get("suite"), 99), bool(m.get("quick"))))
    results = {}
    for path in sorted((root / "runs").glob("*.json")):
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            log.warning("ignoring unreadable result %s", path)
            continue
        results[data.get("run_id", path.stem)] = data
    return Bench(root, manifests, results)


# ---------------------------------------------------------------------------------------------
# Small helpers


@dataclass
class _Ctx:
    bench: Bench
    manifest: dict[str, Any]
    specs: list[RunSpec]

    @property
    def name(self) -> str:
        return str(self.manifest["suite"]) + ("-quick" if self.manifest.get("quick") else "")

    def figure(self, what: str) -> Path:
        return self.bench.root / "figures" / f"{self.name}_{what}.png"

    def table(self, what: str) -> Path:
        return self.bench.root / "tables" / f"{self.name}_{what}.csv"

    def rel(self, path: Path) -> str:
        return path.relative_to(self.bench.root).as_posix()


def _unique(items: Sequence[Any]) -> list[Any]:
    return list(dict.fromkeys(items))


def _mean_wait(r: dict[str, Any]) -> float:
    return float(r["metrics"]["mean_wait_min"])


@dataclass
class _Cell:
    values: list[float]
    status: str  # ok, missing, error, not run

    @property
    def mean(self) -> float:
        return an.mean_std(self.values)[0] if self.values else math.nan

    def text(self, bold: bool = False, digits: int = 2) -> str:
        if not self.values:
            return "-" if self.status == "-" else f"_{self.status}_"
        m, s, n = an.mean_std(self.values)
        t = f"{m:.{digits}f} +- {s:.{digits}f}" if n > 1 else f"{m:.{digits}f}"
        return f"**{t}**" if bold else t


def _cell(b: Bench, specs: Sequence[RunSpec], value: Callable[[dict], float] = _mean_wait) -> _Cell:
    if not specs:
        return _Cell([], "-")
    values, statuses = [], []
    for s in specs:
        r = b.results.get(s.run_id)
        statuses.append(r["status"] if r else "not run")
        if r is not None and r["status"] == "ok":
            v = value(r)
            if v is not None and math.isfinite(v):
                values.append(float(v))
    if values:
        return _Cell(values, "ok")
    for st in ("error", "missing", "not run"):
        if st in statuses:
            return _Cell([], st)
    return _Cell([], "not run")


def _bold_best(cells: Sequence[_Cell]) -> list[bool]:
    means = [c.mean if c.values else math.inf for c in cells]
    best = min(means, default=math.inf)
    return [math.isfinite(best) and m == best for m in means]


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return out


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    return path


def _fmt(x: float | None, digits: int = 2) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _ci_text(ci: an.Interval) -> str:
    if ci.n == 0:
        return "-"
    return ci.text() + (" *" if ci.significant else "")


def _problems(ctx: _Ctx) -> list[str]:
    """One line per (method, status, message) of the runs that did not succeed."""
    seen: dict[tuple[str, str, str], int] = {}
    for s in _unique(ctx.specs):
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


def _scenario_header(key: str) -> str:
    return key


def _search_label(ctx: _Ctx) -> str:
    budgets = _unique(
        (s.search.population, s.search.iterations) for s in ctx.specs if s.search is not None
    )
    return ", ".join(f"population {p} x {i} iterations" for p, i in budgets) or "-"


# ---------------------------------------------------------------------------------------------
# Shared figures


def _first_ok(b: Bench, specs: Sequence[RunSpec]) -> RunSpec | None:
    for s in sorted(specs, key=lambda x: x.run):
        if b.ok(s) is not None and b.records(s) is not None:
            return s
    return None


def _heatmap_figure(
    ctx: _Ctx, by_method: dict[str, list[RunSpec]], city: str, scenario: str, path: Path
) -> Path | None:
    from modevolve.cities import load_city

    slot = an.HEATMAP_SLOT_S.get(city, 600)
    zones = load_city(city).zone_ids
    panels = []
    for method, specs in by_method.items():
        s = _first_ok(ctx.bench, specs)
        if s is None:
            continue
        rec = ctx.bench.records(s)
        assert rec is not None
        done = an.slots_to_finish(rec, slot)
        matrix = an.wait_heatmap(rec, zones, slot, HEATMAP_MAX_SLOTS)
        panels.append((f"{method} ({done} slots)", matrix))
    if not panels:
        return None
    title = f"{city} {scenario}: mean wait per origin zone and pickup slot ({slot} s)"
    return fg.plot_heatmaps(panels, zones, slot, path, title, HEATMAP_MAX_SLOTS)


def _fleet_figure(
    ctx: _Ctx, by_method: dict[str, list[RunSpec]], title: str, path: Path
) -> Path | None:
    panels = []
    for method, specs in by_method.items():
        s = _first_ok(ctx.bench, specs)
        ev = ctx.bench.events(s) if s is not None else None
        if s is None or ev is None:
            continue
        rec = ctx.bench.records(s)
        assert rec is not None
        n = int(ctx.bench.results[s.run_id]["metrics"]["n_vehicles"])
        panels.append((method, *an.fleet_state(rec, ev, n)))
    return fg.plot_fleet(panels, path, title) if panels else None


def _convergence_lines(
    b: Bench, specs: Sequence[RunSpec], label: Callable[[RunSpec], str]
) -> list[tuple[str, list[float], list[float]]]:
    lines = []
    for s in specs:
        r = b.ok(s)
        if r is None or not r.get("convergence"):
            continue
        gens = [row["generation"] for row in r["convergence"]]
        vals = [row["best_mean_wait_min"] for row in r["convergence"]]
        lines.append((label(s), gens, vals))
    return lines


def _figure_line(name: str, path: Path | None, ctx: _Ctx) -> list[str]:
    return [f"![{name}]({ctx.rel(path)})", ""] if path is not None else []


# ---------------------------------------------------------------------------------------------
# Suite renderers


def _render_table(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    city = specs[0].city
    scenarios = _unique(s.scenario for s in specs)
    methods = _unique(s.method for s in specs)
    group = {
        (m, sc): [s for s in specs if s.method == m and s.scenario == sc]
        for m in methods
        for sc in scenarios
    }
    cells = {k: _cell(b, v) for k, v in group.items()}
    best = {
        sc: dict(zip(methods, _bold_best([cells[m, sc] for m in methods]), strict=True))
        for sc in scenarios
    }
    table_no = "Table 1" if city == "nyc" else "Table 2" if city == "chicago" else "paper"
    header = ["Category", "Method", *map(_scenario_header, scenarios)]
    rows, csv_rows = [], []
    for m in methods:
        info = method_info(m)
        rows.append(
            [info.category, info.label, *(cells[m, sc].text(best[sc][m]) for sc in scenarios)]
        )
        paper = [pv.paper_table_value(city, m, sc) for sc in scenarios]
        if any(p is not None for p in paper):
            rows.append(["", f"_paper ({table_no})_", *(f"_{_fmt(p)}_" for p in paper)])
        for sc, p in zip(scenarios, paper, strict=True):
            c = cells[m, sc]
            mean, std, n = an.mean_std(c.values)
            csv_rows.append([city, m, info.label, sc, n, mean, std, c.status, p])
    csv_path = _write_csv(
        ctx.table("main"),
        ["city", "method", "label", "scenario", "runs", "mean_wait_min", "std", "status", "paper"],
        csv_rows,
    )
    lines = [
        f"Mean passenger wait (min); LLM-method search: {_search_label(ctx)}. "
        f"CSV: `{ctx.rel(csv_path)}`.",
        "",
        *_md_table(header, rows),
    ]
    lines += _diff_section(ctx, methods, scenarios, group)
    lines += _problems(ctx)
    lines.append("")
    by_method_last = {m: group[m, scenarios[-1]] for m in methods}
    heat = _heatmap_figure(ctx, by_method_last, city, scenarios[-1], ctx.figure("heatmap"))
    lines += _figure_line(f"heat maps {scenarios[-1]}", heat, ctx)
    panels = []
    for sc in scenarios:
        groups = []
        for m in methods:
            waits = [an.served_waits_min(r) for s in group[m, sc] if (r := b.records(s))]
            if waits:
                groups.append((m, np.concatenate(waits)))
        if groups:
            panels.append((f"{city} {sc}", groups))
    if panels:
        path = fg.plot_wait_distributions(panels, ctx.figure("waits"), f"{city}: waits per method")
        lines += _figure_line("wait distributions", path, ctx)
    fleet = _fleet_figure(
        ctx, by_method_last, f"{city} {scenarios[-1]}: fleet state", ctx.figure("fleet")
    )
    lines += _figure_line("fleet state", fleet, ctx)
    conv = [
        (
            f"{city} {sc}",
            _convergence_lines(
                b, [s for s in specs if s.scenario == sc], lambda s: f"{s.method} run {s.run}"
            ),
        )
        for sc in scenarios
    ]
    conv = [(n, ls) for n, ls in conv if ls]
    if conv:
        path = fg.plot_curves(conv, ctx.figure("convergence"), f"{city}: convergence")
        lines += _figure_line("convergence", path, ctx)
    return lines


def _diff_section(
    ctx: _Ctx,
    methods: Sequence[str],
    scenarios: Sequence[str],
    group: dict[tuple[str, str], list[RunSpec]],
) -> list[str]:
    b = ctx.bench
    if "default" not in methods:
        return []
    ref = {s.scenario_key: s for s in ctx.specs if s.method == "default"}

    def paired(s: RunSpec) -> np.ndarray | None:
        r = ref.get(s.scenario_key)
        rec, ref_rec = b.records(s), b.records(r) if r is not None else None
        return an.paired_wait_diffs(rec, ref_rec) if rec and ref_rec else None

    header = ["Method", *scenarios, "all (t)"]
    rows, csv_rows = [], []
    for m in methods:
        if m == "default":
            continue
        cells, per_scenario = [], []
        for sc in scenarios:
            diffs = [d for s in group[m, sc] if (d := paired(s)) is not None]
            if not diffs:
                cells.append("-")
                continue
            ci = an.bootstrap_interval(np.concatenate(diffs))
            cells.append(_ci_text(ci))
            per_scenario.append(ci.mean)
            csv_rows.append([m, sc, ci.n, ci.mean, ci.low, ci.high, ci.method])
        if not per_scenario:
            continue  # no run of this method has a result: listed under "Runs without a result"
        allci = an.t_interval(per_scenario)
        cells.append(_ci_text(allci))
        if allci.n:
            csv_rows.append([m, "all", allci.n, allci.mean, allci.low, allci.high, allci.method])
        rows.append([method_info(m).label, *cells])
    path = _write_csv(
        ctx.table("diff_vs_default"),
        ["method", "scenario", "n", "mean_diff_min", "ci_low", "ci_high", "ci"],
        csv_rows,
    )
    return [
        "",
        f"Paired difference against the default objective (min; negative = shorter waits). "
        f"CSV: `{ctx.rel(path)}`.",
        "",
        *_md_table(header, rows),
    ]


def _comp_label(comp: str) -> str:
    return {
        "sys+geo+data": "P_sys + P_geo + P_data",
        "sys+geo+model": "P_sys + P_geo + P_model",
        "sys+geo+model+restriction": "+ P_restriction",
    }.get(comp, comp)


def _paper_shape(spec: RunSpec) -> str:
    from modevolve.experiments.suites import shape_of

    p, c, t = shape_of(spec.scenario)
    return f"P{p}_C{c}_T{t}"


def _render_composition(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    comps = _unique(s.search.composition for s in specs if s.search)
    scenarios = _unique(s.scenario for s in specs)
    shape = {sc: _paper_shape(next(s for s in specs if s.scenario == sc)) for sc in scenarios}
    group = {
        (c, sc): [s for s in specs if s.search and s.search.composition == c and s.scenario == sc]
        for c in comps
        for sc in scenarios
    }
    cells = {k: _cell(b, v) for k, v in group.items()}
    best = {
        sc: dict(zip(comps, _bold_best([cells[c, sc] for c in comps]), strict=True))
        for sc in scenarios
    }
    header = [
        "Prompt composition",
        *(f"{shape[sc]} ({sc})" if sc != shape[sc] else sc for sc in scenarios),
    ]
    rows, csv_rows = [], []
    for c in comps:
        rows.append([_comp_label(c), *(cells[c, sc].text(best[sc][c]) for sc in scenarios)])
        paper = [pv.PROMPT_COMPOSITION.get(c, {}).get(shape[sc]) for sc in scenarios]
        if any(paper):
            cells_p = (f"_{p[0]:.2f} +- {p[1]:.2f}_" if p else "-" for p in paper)
            rows.append(["_paper (Table 3)_", *cells_p])
        for sc in scenarios:
            m, s, n = an.mean_std(cells[c, sc].values)
            csv_rows.append([c, shape[sc], sc, n, m, s, cells[c, sc].status])
    path = _write_csv(
        ctx.table("composition"),
        ["composition", "shape", "scenario", "runs", "mean_wait_min", "std", "status"],
        csv_rows,
    )
    lines = [f"Best evolved mean wait (min). CSV: `{ctx.rel(path)}`.", "", *_md_table(header, rows)]
    runs = sorted(_unique(s.run for s in specs))
    err_header = [
        "Scenario",
        "Prompt composition",
        *(f"Run {r + 1}" for r in runs),
        "Avg.",
        "all iterations",
        "paper avg.",
    ]
    err_rows, err_csv = [], []
    for sc in scenarios:
        for c in comps:
            per_run = []
            for r in runs:
                s = next((x for x in group[c, sc] if x.run == r), None)
                res = b.ok(s) if s is not None else None
                per_run.append(res["search"]["last_error_rate"] * 100 if res else None)
            overall = _cell(b, group[c, sc], lambda r: 100 * r["search"]["error_rate"])
            vals = [v for v in per_run if v is not None]
            avg = float(np.mean(vals)) if vals else None
            paper = pv.ERROR_RATES.get(shape[sc], {}).get(c)
            err_rows.append(
                [
                    shape[sc],
                    _comp_label(c),
                    *(_pct(v) for v in per_run),
                    _pct(avg),
                    _pct(overall.mean if overall.values else None),
                    _pct(paper[3]) if paper else "-",
                ]
            )
            err_csv.append([shape[sc], c, *per_run, avg, paper[3] if paper else None])
    epath = _write_csv(
        ctx.table("error_rates"),
        ["shape", "composition", *(f"run{r + 1}_pct" for r in runs), "avg_pct", "paper_avg_pct"],
        err_csv,
    )
    lines += [
        "",
        "Error rate of the answers (invalid objectives / responses) at the last iteration, "
        f"and over all iterations. CSV: `{ctx.rel(epath)}`.",
        "",
        *_md_table(err_header, err_rows),
    ]
    conv = [
        (
            f"{shape[sc]}",
            _convergence_lines(
                b,
                [s for s in specs if s.scenario == sc],
                lambda s: f"{s.search.composition} r{s.run}",
            ),
        )
        for sc in scenarios
    ]
    conv = [(n, ls) for n, ls in conv if ls]
    lines += [*_problems(ctx), ""]
    if conv:
        path2 = fg.plot_curves(conv, ctx.figure("convergence"), "prompt composition: convergence")
        lines += _figure_line("convergence", path2, ctx)
    return lines


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{v:.1f}%"


def _render_query(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    loops = _unique(s.search.loop for s in specs if s.search)
    runs = sorted(_unique(s.run for s in specs))
    names = {"open": "Single open-loop", "closed": "Dynamic closed-loop"}
    header = ["Query mechanism", *(f"Run {r + 1}" for r in runs), "Avg."]
    rows, csv_rows = [], []
    by_loop = {lp: [s for s in specs if s.search and s.search.loop == lp] for lp in loops}
    for lp in loops:
        per_run = [_cell(b, [s for s in by_loop[lp] if s.run == r]) for r in runs]
        avg = _cell(b, by_loop[lp])
        rows.append([names.get(lp, lp), *(c.text() for c in per_run), avg.text()])
        paper = pv.QUERY_MECHANISM.get(lp)
        if paper:
            rows.append(
                [
                    "_paper (Table 4)_",
                    *(f"_{v:.2f}_" for v in paper[: len(runs)]),
                    f"_{paper[3]:.2f}_",
                ]
            )
        csv_rows.append([lp, *(c.mean for c in per_run), avg.mean])
    path = _write_csv(ctx.table("query"), ["loop", *(f"run{r + 1}" for r in runs), "avg"], csv_rows)
    lines = [
        f"Best evolved mean wait (min) on {specs[0].scenario_label}. CSV: `{ctx.rel(path)}`.",
        "",
        *_md_table(header, rows),
    ]
    gens: dict[int, dict[str, list[tuple[float, float]]]] = {}
    for lp in loops:
        for s in by_loop[lp]:
            r = b.ok(s)
            for row in r.get("convergence", []) if r else []:
                gens.setdefault(int(row["generation"]), {}).setdefault(lp, []).append(
                    (row["queries"] or 0.0, row["tokens"] or 0.0)
                )
    if gens:
        cost_rows, cost_csv = [], []
        for g in sorted(gens):
            cells = []
            for lp in loops:
                v = gens[g].get(lp, [])
                q = float(np.mean([x[0] for x in v])) if v else math.nan
                t = float(np.mean([x[1] for x in v])) if v else math.nan
                cells += [_fmt(q, 1), _fmt(t, 0)]
                cost_csv.append([g, lp, q, t])
            cost_rows.append([str(g), *cells])
        cpath = _write_csv(
            ctx.table("query_cost"), ["generation", "loop", "queries", "tokens"], cost_csv
        )
        lines += [
            "",
            f"Cost per iteration (mean over runs). CSV: `{ctx.rel(cpath)}`.",
            "",
            *_md_table(
                ["Generation", *(f"{lp} {k}" for lp in loops for k in ("queries", "tokens"))],
                cost_rows,
            ),
        ]
    lines += [*_problems(ctx), ""]
    conv = _convergence_lines(b, specs, lambda s: f"{s.search.loop} run {s.run + 1}")
    if conv:
        p = fg.plot_curves(
            [(specs[0].scenario_label, conv)],
            ctx.figure("convergence"),
            "open vs closed loop: convergence",
        )
        lines += _figure_line("convergence", p, ctx)
    return lines


def _final(r: dict[str, Any], key: str) -> float:
    conv = r.get("convergence") or []
    if not conv:
        return math.nan
    last = conv[-1]
    if key == "best":
        return float(last["best_mean_wait_min"])
    n = float(r["metrics"]["n_requests"]) or 1.0
    return float(last["mean_fitness"]) / n / 60.0


def _render_grid(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    hs = sorted(_unique(s.search.hmcr for s in specs if s.search))
    ps = sorted(_unique(s.search.par for s in specs if s.search))
    best = np.full((len(hs), len(ps)), np.nan)
    mean = np.full((len(hs), len(ps)), np.nan)
    rows, csv_rows = [], []
    for i, h in enumerate(hs):
        row = [str(h)]
        for j, p in enumerate(ps):
            g = [s for s in specs if s.search and s.search.hmcr == h and s.search.par == p]
            cb = _cell(b, g, lambda r: _final(r, "best"))
            cm = _cell(b, g, lambda r: _final(r, "mean"))
            best[i, j], mean[i, j] = cb.mean, cm.mean
            row.append(f"{cb.text()} / {cm.text()}")
            csv_rows.append([h, p, len(cb.values), cb.mean, cm.mean])
        rows.append(row)
    path = _write_csv(
        ctx.table("grid"), ["hmcr", "par", "runs", "best_last_min", "mean_last_min"], csv_rows
    )
    lines = [
        f"Mean wait (min) at the last iteration on {specs[0].scenario_label}: best individual / "
        f"population mean. CSV: `{ctx.rel(path)}`.",
        "",
        *_md_table(["HMCR \\ PAR", *map(str, ps)], rows),
        *_problems(ctx),
        "",
    ]
    if np.isfinite(best).any():
        fig = fg.plot_grid(
            [("best at last iteration", best), ("population mean at last iteration", mean)],
            hs,
            ps,
            ctx.figure("grid"),
            f"HMCR x PAR on {specs[0].scenario_label}",
        )
        lines += _figure_line("HMCR x PAR", fig, ctx)
        panels = [
            (
                f"PAR {p}",
                _convergence_lines(
                    b,
                    [s for s in specs if s.search and s.search.par == p],
                    lambda s: f"HMCR {s.search.hmcr} r{s.run}",
                ),
            )
            for p in ps
        ]
        curves = fg.plot_curves(panels, ctx.figure("convergence"), "HMCR x PAR: convergence")
        lines += _figure_line("convergence per PAR", curves, ctx)
    return lines


def _render_temperature(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    temps = sorted(_unique(s.search.temperature for s in specs if s.search))
    scenarios = _unique(s.scenario for s in specs)
    cells = {
        (t, sc): _cell(
            b,
            [s for s in specs if s.search and s.search.temperature == t and s.scenario == sc],
            lambda r: _final(r, "best"),
        )
        for t in temps
        for sc in scenarios
    }
    best = {
        sc: dict(zip(temps, _bold_best([cells[t, sc] for t in temps]), strict=True))
        for sc in scenarios
    }
    rows = [[str(t), *(cells[t, sc].text(best[sc][t]) for sc in scenarios)] for t in temps]
    path = _write_csv(
        ctx.table("temperature"),
        ["temperature", "scenario", "runs", "best_last_min"],
        [[t, sc, len(cells[t, sc].values), cells[t, sc].mean] for t in temps for sc in scenarios],
    )
    proposers = {r["search"]["proposer"] for s in specs if (r := b.ok(s)) and "search" in r}
    note = (
        " The offline proposer does not sample with a temperature, so its rows coincide; run "
        "with `--proposer llm` for the study."
        if any("no LLM" in str(p) for p in proposers)
        else ""
    )
    lines = [
        f"Best mean wait (min) at the last iteration per temperature.{note} "
        f"CSV: `{ctx.rel(path)}`.",
        "",
        *_md_table(
            [
                "Temperature",
                *(_paper_shape(next(s for s in specs if s.scenario == sc)) for sc in scenarios),
            ],
            rows,
        ),
        *_problems(ctx),
        "",
    ]
    panels = []
    for sc in scenarios:
        curves: dict[float, list[list[float]]] = {}
        for s in specs:
            r = b.ok(s)
            if s.scenario != sc or r is None or not s.search or not r.get("convergence"):
                continue
            curves.setdefault(s.search.temperature, []).append(
                [row["best_mean_wait_min"] for row in r["convergence"]]
            )
        if len(curves) != len(temps):
            continue
        n_it = min(len(c) for v in curves.values() for c in v)
        z = np.array([np.mean([c[:n_it] for c in curves[t]], axis=0) for t in temps])
        label = _paper_shape(next(s for s in specs if s.scenario == sc))
        panels.append((label, list(range(n_it)), temps, z))
    if panels:
        fig = fg.plot_landscape(panels, ctx.figure("landscape"), "cost landscape: temperature")
        lines += _figure_line("temperature landscape", fig, ctx)
    return lines


def _render_heatmap(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    lines = []
    rows = []
    for city in _unique(s.city for s in specs):
        for sc in _unique(s.scenario for s in specs if s.city == city):
            here = [s for s in specs if s.city == city and s.scenario == sc]
            by_method = {
                m: [s for s in here if s.method == m] for m in _unique(s.method for s in here)
            }
            slot = an.HEATMAP_SLOT_S.get(city, 600)
            for m, g in by_method.items():
                s = _first_ok(b, g)
                rec = b.records(s) if s is not None else None
                c = _cell(b, g)
                rows.append(
                    [
                        city,
                        sc,
                        method_info(m).label,
                        c.text(),
                        str(an.slots_to_finish(rec, slot)) if rec else "-",
                    ]
                )
            fig = _heatmap_figure(ctx, by_method, city, sc, ctx.figure(f"heatmap_{city}_{sc}"))
            lines += _figure_line(f"heat maps {city} {sc}", fig, ctx)
    table = _md_table(["City", "Scenario", "Method", "mean wait (min)", "slots to finish"], rows)
    return [
        "Slots to finish: pickup-time slots until the last pickup.",
        "",
        *table,
        *_problems(ctx),
        "",
        *lines,
    ]


def _render_seeds(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    lines: list[str] = []
    csv_rows = []
    for city in _unique(s.city for s in specs):
        here = [s for s in specs if s.city == city]
        shapes = _unique(s.scenario for s in here)
        methods = _unique(s.method for s in here)
        cells = {
            (m, sh): _cell(b, [s for s in here if s.method == m and s.scenario == sh])
            for m in methods
            for sh in shapes
        }
        best = {
            sh: dict(zip(methods, _bold_best([cells[m, sh] for m in methods]), strict=True))
            for sh in shapes
        }
        rows = [
            [method_info(m).label, *(cells[m, sh].text(best[sh][m]) for sh in shapes)]
            for m in methods
        ]
        lines += [
            f"**{city}** (mean +- std over scenario seeds)",
            "",
            *_md_table(["Method", *shapes], rows),
            "",
        ]
        if "default" in methods:
            drows = []
            for m in methods:
                if m == "default":
                    continue
                row = [method_info(m).label]
                for sh in shapes:
                    diffs = []
                    for s in here:
                        if s.method != m or s.scenario != sh:
                            continue
                        ref = next(
                            (
                                x
                                for x in here
                                if x.method == "default" and x.scenario_key == s.scenario_key
                            ),
                            None,
                        )
                        r, rr = b.ok(s), b.ok(ref) if ref is not None else None
                        if r is not None and rr is not None:
                            diffs.append(_mean_wait(r) - _mean_wait(rr))
                    ci = an.t_interval(diffs)
                    row.append(_ci_text(ci))
                    csv_rows.append([city, m, sh, ci.n, ci.mean, ci.low, ci.high])
                drows.append(row)
            lines += [
                "Paired difference against default over seeds (min, 95% t interval)",
                "",
                *_md_table(["Method", *shapes], drows),
                "",
            ]
    path = _write_csv(
        ctx.table("seeds_diff"),
        ["city", "method", "shape", "seeds", "mean_diff_min", "ci_low", "ci_high"],
        csv_rows,
    )
    return [*lines, f"CSV: `{ctx.rel(path)}`.", *_problems(ctx), ""]


def _render_transfer(ctx: _Ctx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    header = [
        "Trained on",
        "Target",
        "Group",
        "Transferred",
        "Default",
        "Diff vs default",
        "Evolved on the training scenario",
    ]
    rows, csv_rows = [], []
    for train in _unique(s.tag("train") for s in specs if s.tag("train")):
        train_specs = [s for s in specs if s.tag("train") == train and s.tag("role") == "train"]
        trained = _cell(b, train_specs)
        targets = _unique(
            (s.tag("group"), s.scenario_key)
            for s in specs
            if s.tag("train") == train and s.tag("role") == "transfer"
        )
        for grp, key in targets:
            tr = [
                s
                for s in specs
                if s.tag("role") == "transfer" and s.tag("train") == train and s.scenario_key == key
            ]
            ref = [s for s in specs if s.tag("role") == "reference" and s.scenario_key == key]
            ct, cd = _cell(b, tr), _cell(b, ref[:1])
            r0 = _first_ok(b, ref)
            ref_rec = b.records(r0) if r0 is not None else None
            diffs = [
                an.paired_wait_diffs(rec, ref_rec)
                for s in tr
                if ref_rec is not None and (rec := b.records(s)) is not None
            ]
            ci = (
                an.bootstrap_interval(np.concatenate(diffs))
                if diffs
                else an.Interval(math.nan, math.nan, math.nan, 0, "bootstrap")
            )
            label = tr[0].scenario_label if tr else str(key)
            rows.append(
                [
                    train,
                    f"{key[0]} {label}",
                    grp,
                    ct.text(),
                    cd.text(),
                    _ci_text(ci),
                    trained.text(),
                ]
            )
            csv_rows.append([train, key[0], label, grp, ct.mean, cd.mean, ci.mean, ci.low, ci.high])
    path = _write_csv(
        ctx.table("transfer"),
        [
            "train",
            "city",
            "target",
            "group",
            "transferred_min",
            "default_min",
            "diff_min",
            "ci_low",
            "ci_high",
        ],
        csv_rows,
    )
    return [
        "The best objective of each training run replayed on held-out scenarios (a scenario "
        "with more decision steps than the training one reuses the last step's objective). "
        f"Mean wait (min). CSV: `{ctx.rel(path)}`.",
        "",
        *_md_table(header, rows),
        *_problems(ctx),
        "",
    ]


RENDERERS: dict[str, Callable[[_Ctx], list[str]]] = {
    "table": _render_table,
    "composition": _render_composition,
    "query": _render_query,
    "grid": _render_grid,
    "temperature": _render_temperature,
    "heatmap": _render_heatmap,
    "seeds": _render_seeds,
    "transfer": _render_transfer,
}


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
        ctx = _Ctx(b, m, specs)
        done = sum(1 for s in _unique(specs) if b.ok(s) is not None)
        lines += [
            f"## {m['title']}" + (" (quick)" if m.get("quick") else ""),
            "",
            f"Suite `{m['suite']}` v{m['version']}: {m['description']}"
            + (f" Quick budget: {m['quick_note']}" if m.get("quick") else ""),
            f"Proposer for ours: `{m.get('proposer')}`. {done}/{len(_unique(specs))} runs done.",
            "",
        ]
        renderer = RENDERERS.get(m["kind"])
        if renderer is None or not specs:
            lines += [f"(no renderer for suite kind {m['kind']!r})", ""]
            continue
        lines += renderer(ctx)
    out = b.root / "report.md"
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return out


def is_bench_dir(path: Path) -> bool:
    return (path / "suites").is_dir() and any((path / "suites").glob("*.json"))


def is_evolution_dir(path: Path) -> bool:
    return all((path / f).is_file() for f in ("config.json", "summary.json", "convergence.csv"))


def report_any(path: str | Path) -> Path:
    """Report a bench directory (`report_dir`) or an evolution run directory
    (`modevolve.evolve.report.report_evolution`); returns the written report.md."""
    p = Path(path)
    if is_bench_dir(p):
        return report_dir(p)
    if is_evolution_dir(p):
        from modevolve.evolve.report import report_evolution

        return report_evolution(p)
    raise ModevolveError(
        f"{p}: neither a bench directory (suites/*.json) nor a finished evolution run directory "
        "(config.json, summary.json, convergence.csv)"
    )
