"""The report of the held-out suite at another budget (`heldout-8x`, `bench heldout --budget
N`): the held-out table at that budget (`report_heldout.render_heldout`), then, per cell, each
method's test mean at the paper's budget (55) beside its mean at the suite's, and Ours (best)'s
rank and paired tests at both budgets (issue 22: more budget must never be mistaken for a better
method).

The paper-budget runs are the `heldout` suite's: the same specs with the paper's `budget` (their
run ids), read from the same bench directory where they exist.
Methods without a search (insertion, Full RL, ...) are the same runs at both budgets; their
paired tests against Ours (best) change only through Ours (best). `p change`: the two-sided
Wilcoxon signed-rank test of a search method's 8x means against its paper-budget means, paired
over test instances (each first averaged over the method's runs, as in `report_heldout`).
Columns named `_8x` hold the suite's budget (`budget_8x`), whatever its factor.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from statistics import fmean
from typing import Any

from modevolve.experiments.report_cells import SuiteCtx
from modevolve.experiments.report_heldout import (
    HELDOUT_REFERENCE,
    NOT_RANKED,
    Cell,
    label,
    paired_diff,
    paired_p,
    per_instance,
    raw_rows,
    render_heldout,
)
from modevolve.experiments.report_tables import fmt, md_table, write_csv
from modevolve.experiments.suites import HELDOUT_FULL, REPOSITION_ROW, RunSpec, shape_of
from modevolve.registry import method_info

COLUMNS = (
    "city",
    "shape",
    "semantics",
    "method",
    "budget_base",
    "budget_8x",
    "n_test",
    "mean_wait_base_min",
    "mean_wait_8x_min",
    "change_8x_minus_base_min",
    "p_change",
    "diff_ours_best_minus_method_base_min",
    "p_vs_ours_best_base",
    "diff_ours_best_minus_method_8x_min",
    "p_vs_ours_best_8x",
    "ours_best_rank_base",
    "ours_best_rank_8x",
    "ranked_base",
    "ranked_8x",
)
Table = dict[str, dict[int, float]]  # method -> scenario seed -> mean wait over runs


def base_specs(specs: Sequence[RunSpec], base: int = HELDOUT_FULL.budget) -> list[RunSpec]:
    """The `base`-budget counterparts of `specs`: each search run at budget `base` (the
    `heldout` suite's run of the same method, seed and sets), a run of a search's policy
    (`ours-best+reposition-lp`) with its source at `base`, the rest as is."""

    def at_base(s: RunSpec) -> RunSpec:
        if s.sets is not None:
            return replace(s, budget=base)
        if s.source is not None and s.source.sets is not None:
            return replace(s, source=at_base(s.source))
        return s

    return [at_base(s) for s in specs]


def rank(methods: Mapping[str, Mapping[int, float]], method: str) -> int | None:
    """The 1-based position of `method` by mean wait among the cell's policies (the
    clairvoyant reference and the lower bound aside); None when it has no result."""
    if method not in methods:
        return None
    means = {m: fmean(v.values()) for m, v in methods.items() if m not in NOT_RANKED and v}
    return 1 + sum(1 for m, x in means.items() if m != method and x < means[method])


@dataclass(frozen=True)
class BudgetRow:
    """One method of one cell at both budgets (None: no result at that budget)."""

    cell: Cell
    method: str
    n_test: int
    base: float | None
    big: float | None
    p_change: float | None
    diff_base: float | None
    p_base: float | None
    diff_big: float | None
    p_big: float | None

    @property
    def change(self) -> float | None:
        return None if self.base is None or self.big is None else self.big - self.base


def _vs_ref(table: Table, m: str) -> tuple[float | None, float | None]:
    ref, other = table.get(HELDOUT_REFERENCE), table.get(m)
    if ref is None or other is None or m == HELDOUT_REFERENCE or m in NOT_RANKED:
        return None, None
    return paired_diff(ref, other), paired_p(ref, other)[1]


def _mean(table: Table, m: str) -> float | None:
    v = table.get(m)
    return fmean(v.values()) if v else None


def budget_rows(base: Table, big: Table, cell: Cell) -> list[BudgetRow]:
    """The rows of one cell: every method of the suite's table in its order, then those with
    results at the base budget only."""
    out = []
    for m in [*big, *(m for m in base if m not in big)]:
        # a search's row, or its policy's with repositioning (`ours-best+reposition-lp`)
        searched = method_info(m.partition(REPOSITION_ROW)[0]).searches and m not in NOT_RANKED
        both = searched and m in base and m in big
        p_change = paired_p(big[m], base[m])[1] if both else None
        out.append(
            BudgetRow(
                cell,
                m,
                len(big.get(m) or base[m]),
                _mean(base, m),
                _mean(big, m),
                p_change,
                *_vs_ref(base, m),
                *_vs_ref(big, m),
            )
        )
    return out


def compare(
    specs: Sequence[RunSpec], results: Mapping[str, dict[str, Any]], base_budget: int
) -> dict[Cell, tuple[Table, Table]]:
    """cell -> (`base_budget` table, the suite's table) for every cell with results."""
    big = per_instance(raw_rows(specs, results))
    base = per_instance(raw_rows(base_specs(specs, base_budget), results))
    order = {m: i for i, m in enumerate(dict.fromkeys(s.method for s in specs))}
    out = {}
    for cell in sorted(big, key=lambda c: (c[2], c[0], shape_of(c[1]))):
        methods = dict(sorted(big[cell].items(), key=lambda kv: order.get(kv[0], 99)))
        out[cell] = (base.get(cell, {}), methods)
    return out


def render_budgets(ctx: SuiteCtx, base_b: int = HELDOUT_FULL.budget) -> list[str]:
    """The suite's markdown section, against the runs at budget `base_b` (the paper's); writes
    the `heldout_budgets` CSV beside `render_heldout`'s."""
    specs, results = ctx.specs, ctx.bench.results
    big_b = max((s.budget for s in specs if s.sets is not None and s.budget), default=0)
    lines = [
        f"Every search at budget {big_b} simulations of one training instance "
        f"({big_b / base_b:g}x the paper's {base_b}); the methods without a search are the "
        "heldout suite's runs.",
        "",
        *render_heldout(ctx),
    ]
    cells = compare(specs, results, base_b)
    if not cells:
        return lines
    csv_rows: list[list[Any]] = []
    lines += [
        f"Budget {base_b} against budget {big_b} (same test instances; budget-{base_b} runs "
        "from the `heldout` suite in this bench directory, '-' where it has none). Change: "
        f"the {big_b} mean minus the {base_b} mean (negative: more budget waits less); p change: "
        "Wilcoxon signed-rank over test instances. Ours (best) minus it, p: as above, at each "
        "budget.",
        "",
    ]
    for cell, (base, big) in cells.items():
        rows = budget_rows(base, big, cell)
        r_base, r_big = rank(base, HELDOUT_REFERENCE), rank(big, HELDOUT_REFERENCE)
        n_base = sum(1 for m in base if m not in NOT_RANKED)
        n_big = sum(1 for m in big if m not in NOT_RANKED)
        csv_rows += [
            [
                *cell,
                r.method,
                base_b,
                big_b,
                r.n_test,
                r.base,
                r.big,
                r.change,
                r.p_change,
                r.diff_base,
                r.p_base,
                r.diff_big,
                r.p_big,
                r_base,
                r_big,
                n_base,
                n_big,
                ctx.proposer,
            ]
            for r in rows
            if r.method not in NOT_RANKED
        ]
        lines += [
            f"### {cell[0]} {cell[1]}, {cell[2]} semantics: budget {base_b} vs {big_b}",
            "",
            f"Ours (best) ranks {_rank(r_base)} of {n_base} policies at budget {base_b} and "
            f"{_rank(r_big)} of {n_big} at budget {big_b} (1: lowest mean wait; a method "
            "without runs at a budget is not ranked there).",
            "",
        ]
        header = (
            "method",
            f"mean @{base_b}",
            f"mean @{big_b}",
            "change",
            "p change",
            f"Ours (best) minus it @{base_b}",
            f"p @{base_b}",
            f"Ours (best) minus it @{big_b}",
            f"p @{big_b}",
        )
        body = [
            [
                label(r.method),
                _f(r.base),
                _f(r.big),
                _d(r.change),
                _p(r.p_change),
                _d(r.diff_base),
                _p(r.p_base),
                _d(r.diff_big),
                _p(r.p_big),
            ]
            for r in rows
            if r.method not in NOT_RANKED
        ]
        lines += [*md_table(header, body), ""]
    write_csv(ctx.table("heldout_budgets"), [*COLUMNS, "proposer"], csv_rows)
    return lines


def _f(x: float | None) -> str:
    return "-" if x is None else fmt(x)


def _d(d: float | None) -> str:
    return "-" if d is None else f"{d:+.2f}"


def _p(p: float | None) -> str:
    return "-" if p is None else f"{p:.3g}" + (" *" if p < 0.05 else "")


def _rank(r: int | None) -> str:
    return "-" if r is None else str(r)
