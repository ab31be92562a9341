"""The renderers of a bench report, one per suite kind: each aggregates the suite's runs into
tables (markdown and CSV) and figures and returns its section's markdown lines."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from modevolve.experiments import analysis as an
from modevolve.experiments import figures as fg
from modevolve.experiments import paper_values as pv
from modevolve.experiments.report_budgets import render_budgets
from modevolve.experiments.report_cells import (
    SuiteCtx,
    best_per_column,
    by_row_and_scenario,
    cell,
    final_wait,
    first_ok,
    mean_wait,
    unique,
)
from modevolve.experiments.report_figures import (
    HEATMAP_MAX_SLOTS,
    convergence_lines,
    convergence_panels,
    figure_line,
    fleet_figure,
    heatmap_figure,
    heatmap_row,
    wait_panels,
)
from modevolve.experiments.report_heldout import render_heldout
from modevolve.experiments.report_tables import (
    BOUND_NOTE,
    LOWER_BOUND,
    LOWER_BOUND_LABEL,
    REFERENCE_CATEGORY,
    ci_text,
    comp_label,
    fmt,
    md_table,
    paper_shape,
    pct,
    problems,
    search_label,
    suite_csv,
)
from modevolve.experiments.suites import DIFF_REFERENCE, RunSpec, SearchBudget
from modevolve.registry import method_info
from modevolve.scenarios import resolve_scenario


def lower_bounds(specs: Sequence[RunSpec], scenarios: Sequence[str]) -> dict[str, float]:
    """The proven lower bound on the mean wait (min) of each scenario of a table (one linear
    assignment each, computed from the scenario, no run needed)."""
    from modevolve.baselines.clairvoyant import wait_lower_bound

    out = {}
    for sc in scenarios:
        spec = next(s for s in specs if s.scenario == sc)
        seed = spec.scenario_seed if spec.scenario_seed is not None else 0
        out[sc] = wait_lower_bound(resolve_scenario(spec.city, sc, seed=seed))
    return out


def _search(field: str) -> Callable[[RunSpec], object]:
    """A run's search setting `field` (None for a run without a search)."""
    return lambda s: getattr(s.search, field) if s.search else None


def _render_table(ctx: SuiteCtx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    city = specs[0].city
    scenarios = unique(s.scenario for s in specs)
    methods = unique(s.method for s in specs)
    group = by_row_and_scenario(specs, methods, scenarios, lambda s: s.method)
    cells = {k: cell(b, v) for k, v in group.items()}
    ranked = [m for m in methods if not method_info(m).reference]  # a reference is never best
    best = best_per_column(cells, ranked, scenarios)
    table_no = "Table 1" if city == "nyc" else "Table 2" if city == "chicago" else "paper"
    header = ["Category", "Method", *scenarios]
    rows, csv_rows = [], []
    for m in methods:
        info = method_info(m)
        rows.append(
            [
                info.category,
                info.label,
                *(cells[m, sc].text(best[sc].get(m, False)) for sc in scenarios),
            ]
        )
        paper = [pv.paper_table_value(city, m, sc) for sc in scenarios]
        if any(p is not None for p in paper):
            rows.append(["", f"_paper ({table_no})_", *(f"_{fmt(p)}_" for p in paper)])
        for sc, p in zip(scenarios, paper, strict=True):
            c = cells[m, sc]
            mean, std, n = an.mean_std(c.values)
            csv_rows.append([city, m, info.label, sc, n, mean, std, c.status, p])
    bounds = lower_bounds(specs, scenarios)
    rows.append([REFERENCE_CATEGORY, LOWER_BOUND_LABEL, *(fmt(bounds[sc]) for sc in scenarios)])
    for sc in scenarios:
        csv_rows.append([city, LOWER_BOUND, LOWER_BOUND_LABEL, sc, 1, bounds[sc], 0.0, "ok", None])
    csv_path = suite_csv(
        ctx,
        "main",
        ["city", "method", "label", "scenario", "runs", "mean_wait_min", "std", "status", "paper"],
        csv_rows,
    )
    lines = [
        f"Mean passenger wait (min); LLM-method search: {search_label(ctx)}; "
        f"{ctx.proposer} proposer. {BOUND_NOTE} CSV: `{ctx.rel(csv_path)}`.",
        "",
        *md_table(header, rows),
    ]
    lines += _diff_section(ctx, methods, scenarios, group)
    lines += problems(ctx)
    lines.append("")
    by_method_last = {m: group[m, scenarios[-1]] for m in methods}
    heat = heatmap_figure(ctx, by_method_last, city, scenarios[-1], ctx.figure("heatmap"))
    lines += figure_line(f"heat maps {scenarios[-1]}", heat, ctx)
    panels = wait_panels(b, group, methods, scenarios, city)
    if panels:
        title = ctx.titled(f"{city}: waits per method")
        path = fg.plot_wait_distributions(panels, ctx.figure("waits"), title)
        lines += figure_line("wait distributions", path, ctx)
    fleet = fleet_figure(
        ctx, by_method_last, ctx.titled(f"{city} {scenarios[-1]}: fleet state"), ctx.figure("fleet")
    )
    lines += figure_line("fleet state", fleet, ctx)
    conv = convergence_panels(
        b, specs, scenarios, lambda sc: f"{city} {sc}", lambda s: method_info(s.method).label
    )
    if conv:
        title = f"{city}: best mean wait per generation (mean over runs; band: best to worst run)"
        path = fg.plot_curves(conv, ctx.figure("convergence"), ctx.titled(title))
        lines += figure_line("convergence", path, ctx)
    return lines


def _diff_section(
    ctx: SuiteCtx,
    methods: Sequence[str],
    scenarios: Sequence[str],
    group: dict[tuple[str, str], list[RunSpec]],
) -> list[str]:
    b = ctx.bench
    if DIFF_REFERENCE not in methods:
        return []
    ref = {s.scenario_key: s for s in ctx.specs if s.method == DIFF_REFERENCE}

    def paired(s: RunSpec) -> np.ndarray | None:
        r = ref.get(s.scenario_key)
        rec, ref_rec = b.records(s), b.records(r) if r is not None else None
        return an.paired_wait_diffs(rec, ref_rec) if rec and ref_rec else None

    header = ["Method", *scenarios, "all (t)"]
    rows, csv_rows = [], []
    for m in methods:
        if m == DIFF_REFERENCE:
            continue
        cells, per_scenario = [], []
        for sc in scenarios:
            diffs = [d for s in group[m, sc] if (d := paired(s)) is not None]
            if not diffs:
                cells.append("-")
                continue
            ci = an.bootstrap_interval(np.concatenate(diffs))
            cells.append(ci_text(ci))
            per_scenario.append(ci.mean)
            csv_rows.append([m, sc, ci.n, ci.mean, ci.low, ci.high, ci.method])
        if not per_scenario:
            continue  # no run of this method has a result: listed under "Runs without a result"
        allci = an.t_interval(per_scenario)
        cells.append(ci_text(allci))
        if allci.n:
            csv_rows.append([m, "all", allci.n, allci.mean, allci.low, allci.high, allci.method])
        rows.append([method_info(m).label, *cells])
    path = suite_csv(
        ctx,
        "diff_vs_default",
        ["method", "scenario", "n", "mean_diff_min", "ci_low", "ci_high", "ci"],
        csv_rows,
    )
    return [
        "",
        f"Paired difference against the default objective (min; negative = shorter waits). "
        f"CSV: `{ctx.rel(path)}`.",
        "",
        *md_table(header, rows),
    ]


def _budget(spec: RunSpec) -> SearchBudget:
    """The search budget of a run of a search method (an ablation suite's runs all have one)."""
    assert spec.search is not None, spec.run_id
    return spec.search


def _render_composition(ctx: SuiteCtx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    comps = unique(s.search.composition for s in specs if s.search)
    scenarios = unique(s.scenario for s in specs)
    shape = {sc: paper_shape(next(s for s in specs if s.scenario == sc)) for sc in scenarios}
    group = by_row_and_scenario(specs, comps, scenarios, _search("composition"))
    cells = {k: cell(b, v) for k, v in group.items()}
    best = best_per_column(cells, comps, scenarios)
    header = [
        "Prompt composition",
        *(f"{shape[sc]} ({sc})" if sc != shape[sc] else sc for sc in scenarios),
    ]
    rows, csv_rows = [], []
    for c in comps:
        rows.append([comp_label(c), *(cells[c, sc].text(best[sc][c]) for sc in scenarios)])
        paper = [pv.PROMPT_COMPOSITION.get(c, {}).get(shape[sc]) for sc in scenarios]
        if any(paper):
            cells_p = (f"_{p[0]:.2f} +- {p[1]:.2f}_" if p else "-" for p in paper)
            rows.append(["_paper (Table 3)_", *cells_p])
        for sc in scenarios:
            m, sd, n = an.mean_std(cells[c, sc].values)
            csv_rows.append([c, shape[sc], sc, n, m, sd, cells[c, sc].status])
    path = suite_csv(
        ctx,
        "composition",
        ["composition", "shape", "scenario", "runs", "mean_wait_min", "std", "status"],
        csv_rows,
    )
    note = (
        " The offline proposer does not read the prompt, so the three compositions give the same "
        "searches; run with `--proposer llm` for the ablation."
        if ctx.manifest.get("proposer") == "offline"
        else ""
    )
    lines = [
        f"Best evolved mean wait (min).{note} CSV: `{ctx.rel(path)}`.",
        "",
        *md_table(header, rows),
    ]
    runs = sorted(unique(s.run for s in specs))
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
            overall = cell(b, group[c, sc], lambda r: 100 * r["search"]["error_rate"])
            vals = [v for v in per_run if v is not None]
            avg = float(np.mean(vals)) if vals else None
            paper_rates = pv.ERROR_RATES.get(shape[sc], {}).get(c)
            err_rows.append(
                [
                    shape[sc],
                    comp_label(c),
                    *(pct(v) for v in per_run),
                    pct(avg),
                    pct(overall.mean if overall.values else None),
                    pct(paper_rates[3]) if paper_rates else "-",
                ]
            )
            err_csv.append([shape[sc], c, *per_run, avg, paper_rates[3] if paper_rates else None])
    epath = suite_csv(
        ctx,
        "error_rates",
        ["shape", "composition", *(f"run{r + 1}_pct" for r in runs), "avg_pct", "paper_avg_pct"],
        err_csv,
    )
    lines += [
        "",
        "Error rate of the answers (invalid objectives / responses) at the last iteration, "
        f"and over all iterations. CSV: `{ctx.rel(epath)}`.",
        "",
        *md_table(err_header, err_rows),
    ]
    conv = convergence_panels(
        b, specs, scenarios, lambda sc: f"{shape[sc]}", lambda s: comp_label(_budget(s).composition)
    )
    lines += [*problems(ctx), ""]
    title = ctx.titled("prompt composition: convergence")
    path2 = fg.plot_curves(conv, ctx.figure("convergence"), title) if conv else None
    return [*lines, *figure_line("convergence", path2, ctx)]


def _render_query(ctx: SuiteCtx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    loops = unique(s.search.loop for s in specs if s.search)
    runs = sorted(unique(s.run for s in specs))
    names = {"open": "Single open-loop", "closed": "Dynamic closed-loop"}
    header = ["Query mechanism", *(f"Run {r + 1}" for r in runs), "Avg."]
    rows, csv_rows = [], []
    by_loop = {lp: [s for s in specs if s.search and s.search.loop == lp] for lp in loops}
    for lp in loops:
        per_run = [cell(b, [s for s in by_loop[lp] if s.run == r]) for r in runs]
        avg = cell(b, by_loop[lp])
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
    path = suite_csv(ctx, "query", ["loop", *(f"run{r + 1}" for r in runs), "avg"], csv_rows)
    lines = [
        f"Best evolved mean wait (min) on {specs[0].scenario_label}. CSV: `{ctx.rel(path)}`.",
        "",
        *md_table(header, rows),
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
                cells += [fmt(q, 1), fmt(t, 0)]
                cost_csv.append([g, lp, q, t])
            cost_rows.append([str(g), *cells])
        cpath = suite_csv(ctx, "query_cost", ["generation", "loop", "queries", "tokens"], cost_csv)
        lines += [
            "",
            f"Cost per iteration (mean over runs). CSV: `{ctx.rel(cpath)}`.",
            "",
            *md_table(
                ["Generation", *(f"{lp} {k}" for lp in loops for k in ("queries", "tokens"))],
                cost_rows,
            ),
        ]
    lines += [*problems(ctx), ""]
    conv = convergence_lines(b, specs, lambda s: f"{_budget(s).loop} loop")
    if conv:
        p = fg.plot_curves(
            [(specs[0].scenario_label, conv)],
            ctx.figure("convergence"),
            ctx.titled("open vs closed loop: convergence"),
        )
        lines += figure_line("convergence", p, ctx)
    return lines


def _render_grid(ctx: SuiteCtx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    hs = sorted(unique(s.search.hmcr for s in specs if s.search))
    ps = sorted(unique(s.search.par for s in specs if s.search))
    best = np.full((len(hs), len(ps)), np.nan)
    mean = np.full((len(hs), len(ps)), np.nan)
    rows, csv_rows = [], []
    for i, h in enumerate(hs):
        row = [str(h)]
        for j, p in enumerate(ps):
            g = [s for s in specs if s.search and s.search.hmcr == h and s.search.par == p]
            cb = cell(b, g, lambda r: final_wait(r, "best"))
            cm = cell(b, g, lambda r: final_wait(r, "mean"))
            best[i, j], mean[i, j] = cb.mean, cm.mean
            row.append(f"{cb.text()} / {cm.text()}")
            csv_rows.append([h, p, len(cb.values), cb.mean, cm.mean])
        rows.append(row)
    path = suite_csv(
        ctx, "grid", ["hmcr", "par", "runs", "best_last_min", "mean_last_min"], csv_rows
    )
    lines = [
        f"Mean wait (min) at the last iteration on {specs[0].scenario_label}: best individual / "
        f"population mean. CSV: `{ctx.rel(path)}`.",
        "",
        *md_table(["HMCR \\ PAR", *map(str, ps)], rows),
        *problems(ctx),
        "",
    ]
    if np.isfinite(best).any():
        fig = fg.plot_grid(
            [("best at last iteration", best), ("population mean at last iteration", mean)],
            hs,
            ps,
            ctx.figure("grid"),
            ctx.titled(f"HMCR x PAR on {specs[0].scenario_label}"),
        )
        lines += figure_line("HMCR x PAR", fig, ctx)
        panels = [
            (
                f"PAR {p}",
                convergence_lines(
                    b,
                    [s for s in specs if s.search and s.search.par == p],
                    lambda s: f"HMCR {_budget(s).hmcr}",
                ),
            )
            for p in ps
        ]
        title = ctx.titled("HMCR x PAR: convergence")
        curves = fg.plot_curves(panels, ctx.figure("convergence"), title)
        lines += figure_line("convergence per PAR", curves, ctx)
    return lines


def _render_temperature(ctx: SuiteCtx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    temps = sorted(unique(s.search.temperature for s in specs if s.search))
    scenarios = unique(s.scenario for s in specs)
    group = by_row_and_scenario(specs, temps, scenarios, _search("temperature"))
    cells = {k: cell(b, v, lambda r: final_wait(r, "best")) for k, v in group.items()}
    best = best_per_column(cells, temps, scenarios)
    rows = [[str(t), *(cells[t, sc].text(best[sc][t]) for sc in scenarios)] for t in temps]
    path = suite_csv(
        ctx,
        "temperature",
        ["temperature", "scenario", "runs", "best_last_min"],
        [[t, sc, len(cells[t, sc].values), cells[t, sc].mean] for t in temps for sc in scenarios],
    )
    note = (
        " The offline proposer does not sample with a temperature, so its rows coincide; run "
        "with `--proposer llm` for the study."
        if ctx.manifest.get("proposer") == "offline"
        else ""
    )
    lines = [
        f"Best mean wait (min) at the last iteration per temperature.{note} "
        f"CSV: `{ctx.rel(path)}`.",
        "",
        *md_table(
            [
                "Temperature",
                *(paper_shape(next(s for s in specs if s.scenario == sc)) for sc in scenarios),
            ],
            rows,
        ),
        *problems(ctx),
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
        label = paper_shape(next(s for s in specs if s.scenario == sc))
        panels.append((label, list(range(n_it)), temps, z))
    curve = []
    for sc in scenarios:
        ok = [t for t in temps if cells[t, sc].values]
        if not ok:
            continue
        stats = [an.mean_std(cells[t, sc].values) for t in ok]
        mean = [m for m, _, _ in stats]
        label = paper_shape(next(s for s in specs if s.scenario == sc))
        curve.append(
            (label, ok, mean, [m - sd for m, sd, _ in stats], [m + sd for m, sd, _ in stats])
        )
    if curve:
        fig = fg.plot_curves(
            [("best mean wait at the last iteration", curve)],
            ctx.figure("curve"),
            ctx.titled("temperature: mean over runs, band +- 1 sd"),
            xlabel="LLM temperature",
        )
        lines += figure_line("temperature curve", fig, ctx)
    if panels:
        title = ctx.titled("cost landscape: temperature")
        fig = fg.plot_landscape(panels, ctx.figure("landscape"), title)
        lines += figure_line("temperature landscape", fig, ctx)
    return lines


def _render_heatmap(ctx: SuiteCtx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    rows, heat_rows, slots = [], [], []
    scenarios = unique(s.scenario for s in specs)
    for city in unique(s.city for s in specs):
        for sc in unique(s.scenario for s in specs if s.city == city):
            here = [s for s in specs if s.city == city and s.scenario == sc]
            by_method = {
                m: [s for s in here if s.method == m] for m in unique(s.method for s in here)
            }
            slot = an.HEATMAP_SLOT_S.get(city, 600)
            for m, g in by_method.items():
                s = first_ok(b, g)
                rec = b.records(s) if s is not None else None
                c = cell(b, g)
                rows.append(
                    [
                        city,
                        sc,
                        method_info(m).label,
                        c.text(),
                        str(an.slots_to_finish(rec, slot)) if rec else "-",
                    ]
                )
            row = heatmap_row(ctx, by_method, city, sc)
            if row is not None:
                heat_rows.append(row)
                slots.append(f"{city} {slot} s")
    table = md_table(["City", "Scenario", "Method", "mean wait (min)", "slots to finish"], rows)
    fig = None
    if heat_rows:
        title = ctx.titled(
            f"Mean wait (min) per origin zone and pickup slot ({', '.join(slots)}), "
            "every method and city on one colour scale"
        )
        name = "_".join(scenarios)
        fig = fg.plot_heatmaps(heat_rows, ctx.figure(name), title, HEATMAP_MAX_SLOTS, max_cols=6)
    return [
        "Slots to finish: pickup-time slots until the last pickup.",
        "",
        *table,
        *problems(ctx),
        "",
        *figure_line("heat maps", fig, ctx),
    ]


def _render_seeds(ctx: SuiteCtx) -> list[str]:
    b, specs = ctx.bench, ctx.specs
    lines: list[str] = []
    csv_rows = []
    for city in unique(s.city for s in specs):
        here = [s for s in specs if s.city == city]
        shapes = unique(s.scenario for s in here)
        methods = unique(s.method for s in here)
        group = by_row_and_scenario(here, methods, shapes, lambda s: s.method)
        cells = {k: cell(b, v) for k, v in group.items()}
        best = best_per_column(cells, methods, shapes)
        rows = [
            [method_info(m).label, *(cells[m, sh].text(best[sh][m]) for sh in shapes)]
            for m in methods
        ]
        lines += [
            f"**{city}** (mean +- std over scenario seeds)",
            "",
            *md_table(["Method", *shapes], rows),
            "",
        ]
        if DIFF_REFERENCE in methods:
            drows = []
            for m in methods:
                if m == DIFF_REFERENCE:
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
                                if x.method == DIFF_REFERENCE and x.scenario_key == s.scenario_key
                            ),
                            None,
                        )
                        r, rr = b.ok(s), b.ok(ref) if ref is not None else None
                        if r is not None and rr is not None:
                            diffs.append(mean_wait(r) - mean_wait(rr))
                    ci = an.t_interval(diffs)
                    row.append(ci_text(ci))
                    csv_rows.append([city, m, sh, ci.n, ci.mean, ci.low, ci.high])
                drows.append(row)
            lines += [
                "Paired difference against default over seeds (min, 95% t interval)",
                "",
                *md_table(["Method", *shapes], drows),
                "",
            ]
    path = suite_csv(
        ctx,
        "seeds_diff",
        ["city", "method", "shape", "seeds", "mean_diff_min", "ci_low", "ci_high"],
        csv_rows,
    )
    return [*lines, f"CSV: `{ctx.rel(path)}`.", *problems(ctx), ""]


def _render_transfer(ctx: SuiteCtx) -> list[str]:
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
    for train in unique(s.tag("train") for s in specs if s.tag("train")):
        train_specs = [s for s in specs if s.tag("train") == train and s.tag("role") == "train"]
        trained = cell(b, train_specs)
        targets = unique(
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
            ct, cd = cell(b, tr), cell(b, ref[:1])
            r0 = first_ok(b, ref)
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
                    ci_text(ci),
                    trained.text(),
                ]
            )
            csv_rows.append([train, key[0], label, grp, ct.mean, cd.mean, ci.mean, ci.low, ci.high])
    path = suite_csv(
        ctx,
        "transfer",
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
        *md_table(header, rows),
        *problems(ctx),
        "",
    ]


#: The renderer of each suite kind: the markdown of the suite's section (tables and figures
#: written on the way).
RENDERERS: dict[str, Callable[[SuiteCtx], list[str]]] = {
    "table": _render_table,
    "composition": _render_composition,
    "query": _render_query,
    "grid": _render_grid,
    "temperature": _render_temperature,
    "heatmap": _render_heatmap,
    "seeds": _render_seeds,
    "transfer": _render_transfer,
    "heldout": render_heldout,
    "heldout-budgets": render_budgets,
}
