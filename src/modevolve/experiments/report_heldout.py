"""The `heldout` suite's report: per cell (city, shape, semantics) and method the mean wait over
the cell's test instances with a 95% Student-t interval, a paired Wilcoxon signed-rank test of
Ours (best) against every other method over the same test instances, each repositioning
baseline against its method without repositioning, the generalisation gap of each search
method, and the raw rows (one per run x test instance).

A method with several runs (a search's seeds, a learned baseline's training seeds) is first
averaged over its runs on each test instance, so that every method has one value per test
instance and the paired test pairs instances (n = test instances, not runs). The gap is the
in-sample training mean minus the held-out test mean, averaged over runs (negative: the policy
waits longer on unseen instances than on those it searched on).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from modevolve.experiments.report_cells import SuiteCtx
from modevolve.experiments.report_tables import (
    LOWER_BOUND,
    LOWER_BOUND_LABEL,
    fmt,
    md_table,
    write_csv,
)
from modevolve.experiments.suites import REPOSITION_ROW, RunSpec, row_label, shape_of

#: The method every other is tested against.
HELDOUT_REFERENCE = "ours-best"
RAW_COLUMNS = (
    "method",
    "city",
    "shape",
    "semantics",
    "run_seed",
    "scenario_seed",
    "budget",
    "evaluations",
    "llm_calls",
    "mean_wait_min",
    "proposer",
    "empty_per_served_s",
)
#: Methods that are references, not policies (never tested, never ranked).
NOT_RANKED = ("clairvoyant", LOWER_BOUND)
HELDOUT_NOTE = (
    "Mean wait (min) over the cell's test instances (scenario seeds never searched on), with a "
    "95% Student-t interval over instances; a method with several runs is averaged over its runs "
    "on each instance first. p: two-sided Wilcoxon signed-rank test (scipy.stats.wilcoxon) of "
    "Ours (best) against the method, paired over test instances, beside the mean paired "
    "difference (Ours (best) minus the method; negative: Ours (best) waits less). The "
    "clairvoyant reference is a local search with every request known, not a bound; the lower "
    "bound is the proven bound. Neither is tested. Empty driving per served request (s, mean "
    "over instances): to pickups and on repositioning moves; not recorded for a search run's "
    "test simulations."
)

Cell = tuple[str, str, str]  # city, shape, semantics
Bound = Callable[[str, str, int], float]


@dataclass(frozen=True)
class RawRow:
    """One run x test instance."""

    method: str
    city: str
    shape: str
    semantics: str
    run_seed: int
    scenario_seed: int
    budget: int | None
    evaluations: int | None
    llm_calls: int | None
    mean_wait_min: float
    proposer: str
    empty_per_served_s: float | None = None

    @property
    def cell(self) -> Cell:
        return (self.city, self.shape, self.semantics)

    def values(self) -> list[Any]:
        return [getattr(self, c) for c in RAW_COLUMNS]


@dataclass(frozen=True)
class Gap:
    """A search method's training and test means over its runs, and their difference."""

    method: str
    cell: Cell
    runs: int
    train_mean: float
    test_mean: float

    @property
    def gap(self) -> float:
        return self.train_mean - self.test_mean


def raw_rows(specs: Sequence[RunSpec], results: Mapping[str, dict[str, Any]]) -> list[RawRow]:
    """The raw rows of the suite's successful runs (a search run: one per test instance)."""
    rows: list[RawRow] = []
    seen: set[str] = set()
    for s in specs:
        r = results.get(s.run_id)
        if r is None or r.get("status") != "ok" or s.run_id in seen:
            continue
        seen.add(s.run_id)
        shape = s.tag("cell") or s.scenario
        if s.sets is not None:
            h = r["heldout"]
            for item in h["test_per_instance"]:
                rows.append(
                    RawRow(
                        s.row,
                        s.city,
                        shape,
                        s.semantics,
                        s.run,
                        int(item["scenario_seed"]),
                        h.get("budget"),
                        h.get("evaluations"),
                        h.get("llm_calls"),
                        float(item["mean_wait_min"]),
                        str(h.get("proposer") or s.proposer or "offline"),
                    )
                )
            continue
        seed = s.scenario_seed if s.scenario_seed is not None else 0
        m = r["metrics"]
        w, empty = float(m["mean_wait_min"]), m.get("empty_per_served_s")
        rows.append(
            RawRow(s.row, s.city, shape, s.semantics, s.run, seed, None, 1, 0, w, "-", empty)
        )
    return rows


def per_instance(rows: Sequence[RawRow]) -> dict[Cell, dict[str, dict[int, float]]]:
    """cell -> method -> scenario seed -> mean wait averaged over the method's runs."""
    acc: dict[Cell, dict[str, dict[int, list[float]]]] = {}
    for row in rows:
        by_seed = acc.setdefault(row.cell, {}).setdefault(row.method, {})
        by_seed.setdefault(row.scenario_seed, []).append(row.mean_wait_min)
    return {
        cell: {m: {k: statistics.fmean(v) for k, v in seeds.items()} for m, seeds in ms.items()}
        for cell, ms in acc.items()
    }


def empty_driving(rows: Sequence[RawRow]) -> dict[Cell, dict[str, float]]:
    """cell -> method -> mean empty driving per served request (s) over its rows that have it."""
    acc: dict[Cell, dict[str, list[float]]] = {}
    for row in rows:
        if row.empty_per_served_s is not None:
            acc.setdefault(row.cell, {}).setdefault(row.method, []).append(row.empty_per_served_s)
    return {cell: {m: statistics.fmean(v) for m, v in ms.items()} for cell, ms in acc.items()}


def mean_ci(values: Sequence[float]) -> tuple[float, float, float]:
    """Mean and the 95% Student-t interval (low, high); one value: the interval is the value."""
    from scipy import stats

    m = statistics.fmean(values)
    if len(values) < 2:
        return m, m, m
    half = float(stats.t.ppf(0.975, len(values) - 1)) * statistics.stdev(values)
    half /= math.sqrt(len(values))
    return m, m - half, m + half


def paired_diff(ref: Mapping[int, float], other: Mapping[int, float]) -> float | None:
    """The mean of `ref - other` over the instances both have (None: none)."""
    seeds = sorted(set(ref) & set(other))
    return statistics.fmean(ref[s] - other[s] for s in seeds) if seeds else None


def paired_p(ref: Mapping[int, float], other: Mapping[int, float]) -> tuple[int, float | None]:
    """(n, p) of the two-sided Wilcoxon signed-rank test over the instances both have (p=1.0
    when every difference is 0, None with fewer than 2 instances)."""
    from scipy import stats

    seeds = sorted(set(ref) & set(other))
    diffs = [ref[s] - other[s] for s in seeds]
    if len(diffs) < 2:
        return len(diffs), None
    if all(d == 0 for d in diffs):
        return len(diffs), 1.0
    return len(diffs), float(stats.wilcoxon(diffs).pvalue)


def gaps(specs: Sequence[RunSpec], results: Mapping[str, dict[str, Any]]) -> list[Gap]:
    """The generalisation gap of each search method per cell, over its successful runs."""
    acc: dict[tuple[str, Cell], list[tuple[float, float]]] = {}
    seen: set[str] = set()
    for s in specs:
        r = results.get(s.run_id)
        if s.sets is None or r is None or r.get("status") != "ok" or s.run_id in seen:
            continue
        seen.add(s.run_id)
        h = r["heldout"]
        if h.get("train_mean_wait_min") is None or h.get("test_mean_wait_min") is None:
            continue
        key = (s.method, (s.city, s.tag("cell") or s.scenario, s.semantics))
        acc.setdefault(key, []).append(
            (float(h["train_mean_wait_min"]), float(h["test_mean_wait_min"]))
        )
    return [
        Gap(m, cell, len(v), statistics.fmean(a for a, _ in v), statistics.fmean(b for _, b in v))
        for (m, cell), v in acc.items()
    ]


def default_bound(city: str, shape: str, seed: int) -> float:
    """The proven lower bound (min) of the instance (`clairvoyant.wait_lower_bound`)."""
    from modevolve.baselines.clairvoyant import wait_lower_bound
    from modevolve.instance_sets import instance_scenario

    return wait_lower_bound(instance_scenario(city, shape, seed))


def with_bounds(
    table: dict[Cell, dict[str, dict[int, float]]], bound: Bound | None
) -> dict[Cell, dict[str, dict[int, float]]]:
    """`table` with a `lower-bound` method on every test instance of each cell."""
    if bound is None:
        return table
    out = {}
    for cell, methods in table.items():
        seeds = sorted({s for v in methods.values() for s in v})
        out[cell] = {**methods, LOWER_BOUND: {s: bound(cell[0], cell[1], s) for s in seeds}}
    return out


def label(method: str) -> str:
    """A row's label (a repositioning row `<method>+reposition-<policy>` names its policy)."""
    return LOWER_BOUND_LABEL if method == LOWER_BOUND else row_label(method)


def cell_rows(methods: Mapping[str, Mapping[int, float]]) -> list[list[Any]]:
    """One row per method of a cell: method, n, mean, CI low, CI high, vs-reference n, mean
    paired difference (Ours (best) minus the method: negative, Ours (best) waits less), p."""
    ref = methods.get(HELDOUT_REFERENCE)
    out = []
    for m, by_seed in methods.items():
        mean, low, high = mean_ci(list(by_seed.values()))
        n_pair, diff, p = 0, None, None
        if ref is not None and m != HELDOUT_REFERENCE and m not in NOT_RANKED:
            n_pair, p = paired_p(ref, by_seed)
            diff = paired_diff(ref, by_seed)
        out.append([m, len(by_seed), mean, low, high, n_pair, diff, p])
    return out


SUMMARY_COLUMNS = (
    "city",
    "shape",
    "semantics",
    "method",
    "n_test",
    "mean_wait_min",
    "ci95_low",
    "ci95_high",
    "n_paired",
    "diff_ours_best_minus_method_min",
    "p_wilcoxon_vs_ours_best",
    "empty_per_served_s",
)


def summary_rows(
    specs: Sequence[RunSpec], results: Mapping[str, dict[str, Any]], bound: Bound | None
) -> list[list[Any]]:
    """The summary table: a row per cell x method (`SUMMARY_COLUMNS`)."""
    raw = raw_rows(specs, results)
    table, empty = with_bounds(per_instance(raw), bound), empty_driving(raw)
    order = {m: i for i, m in enumerate(dict.fromkeys(s.row for s in specs))}
    order[LOWER_BOUND] = len(order)
    out = []
    for cell in sorted(table, key=lambda c: (c[2], c[0], shape_of(c[1]))):
        methods = dict(sorted(table[cell].items(), key=lambda kv: order.get(kv[0], 99)))
        here = empty.get(cell, {})
        out += [[*cell, *row, here.get(row[0])] for row in cell_rows(methods)]
    return out


REPOSITION_COLUMNS = (
    "city",
    "shape",
    "semantics",
    "method",
    "base",
    "n_paired",
    "mean_wait_min",
    "base_mean_wait_min",
    "change_pct",
    "lower_on",
    "p_wilcoxon_vs_base",
    "empty_per_served_s",
    "base_empty_per_served_s",
    "empty_ratio",
)


def reposition_rows(raw: Sequence[RawRow]) -> list[list[Any]]:
    """Each repositioning row against its own method without repositioning (first-job-wait +
    LP against first-job-wait), paired over the test instances both have: the means, the change
    of the mean in %, on how many instances it waits less, the Wilcoxon p, and the empty driving
    per served request of both and their ratio (`REPOSITION_COLUMNS`)."""
    table, empty = per_instance(raw), empty_driving(raw)
    out: list[list[Any]] = []
    for cell in sorted(table, key=lambda c: (c[2], c[0], shape_of(c[1]))):
        methods, e = table[cell], empty.get(cell, {})
        for m, by_seed in methods.items():
            base = m.partition(REPOSITION_ROW)[0]
            if base == m or base not in methods:
                continue
            seeds = sorted(set(by_seed) & set(methods[base]))
            if not seeds:
                continue
            mean = statistics.fmean(by_seed[k] for k in seeds)
            base_mean = statistics.fmean(methods[base][k] for k in seeds)
            n, p = paired_p(by_seed, methods[base])
            lower = sum(by_seed[k] < methods[base][k] for k in seeds)
            em, eb = e.get(m), e.get(base)
            ratio = em / eb if em is not None and eb else None
            change = 100 * (mean - base_mean) / base_mean if base_mean else None
            out.append([*cell, m, base, n, mean, base_mean, change, lower, p, em, eb, ratio])
    return out


def _reposition_lines(rows: Sequence[Sequence[Any]]) -> list[str]:
    if not rows:
        return []
    lines = [
        "Repositioning against none (the same assignment method without it), paired over the "
        "test instances; p: two-sided Wilcoxon signed-rank; empty: driving to pickups and on "
        "moves per served request (s).",
        "",
    ]
    body = [
        [
            f"{r[0]} {r[1]} {r[2]}",
            label(r[3]),
            label(r[4]),
            str(r[5]),
            fmt(r[6]),
            fmt(r[7]),
            "-" if r[8] is None else f"{r[8]:+.1f}%",
            f"{r[9]}/{r[5]}",
            _p(r[10]),
            "-" if r[11] is None or r[12] is None else f"{r[11]:.0f} / {r[12]:.0f}",
            "-" if r[13] is None else f"{r[13]:.2f}x",
        ]
        for r in rows
    ]
    header = ("cell", "method", "against", "n", "wait", "its wait", "change", "lower on", "p")
    lines += md_table((*header, "empty: it / against", "empty ratio"), body)
    return [*lines, ""]


def render_heldout(ctx: SuiteCtx, bound: Bound | None = default_bound) -> list[str]:
    """The suite's markdown section; writes `heldout`, `heldout_raw` and `heldout_gap` CSVs
    (each with the proposer column)."""
    specs, results = ctx.specs, ctx.bench.results
    raw = raw_rows(specs, results)
    if not raw:
        return ["(no held-out results yet)", ""]
    rows = summary_rows(specs, results, bound)
    proposer = ctx.proposer
    write_csv(ctx.table("heldout_raw"), RAW_COLUMNS, [r.values() for r in raw])
    write_csv(ctx.table("heldout"), [*SUMMARY_COLUMNS, "proposer"], [[*r, proposer] for r in rows])
    gap_rows: list[list[Any]] = [
        [*g.cell, g.method, g.runs, g.train_mean, g.test_mean, g.gap, proposer]
        for g in gaps(specs, results)
    ]
    gap_header = ["city", "shape", "semantics", "method", "runs", "train_mean_wait_min"]
    gap_header += ["test_mean_wait_min", "gap_train_minus_test_min", "proposer"]
    write_csv(ctx.table("heldout_gap"), gap_header, gap_rows)
    moved = reposition_rows(raw)
    if moved:
        columns = [*REPOSITION_COLUMNS, "proposer"]
        write_csv(ctx.table("heldout_reposition"), columns, [[*r, proposer] for r in moved])
    lines = [f"Held-out test instances ({proposer} proposer). {HELDOUT_NOTE}", ""]
    for cell in dict.fromkeys(tuple(r[:3]) for r in rows):
        body = [
            [
                label(r[3]),
                str(r[4]),
                fmt(r[5]),
                f"[{fmt(r[6])}, {fmt(r[7])}]",
                _d(r[9]),
                _p(r[10]),
                "-" if r[11] is None else f"{r[11]:.0f}",
            ]
            for r in rows
            if tuple(r[:3]) == cell
        ]
        lines += [f"### {cell[0]} {cell[1]}, {cell[2]} semantics", ""]
        header = (
            "method",
            "test n",
            "mean wait",
            "95% CI",
            "Ours (best) minus it",
            "p",
            "empty/served (s)",
        )
        lines += md_table(header, body)
        lines.append("")
    lines += _reposition_lines(moved)
    lines += ["Generalisation gap (training mean minus test mean, min; mean over runs):", ""]
    lines += md_table(
        ("cell", "method", "runs", "train", "test", "gap"),
        [
            [f"{r[0]} {r[1]} {r[2]}", label(r[3]), str(r[4])] + [fmt(x) for x in r[5:8]]
            for r in gap_rows
        ],
    )
    return [*lines, ""]


def _d(d: float | None) -> str:
    return "-" if d is None else f"{d:+.2f}"


def _p(p: float | None) -> str:
    return "-" if p is None else f"{p:.3g}" + (" *" if p < 0.05 else "")
