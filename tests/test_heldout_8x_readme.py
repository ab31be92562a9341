"""README's "Held-out results at 8x the budget" table equals the committed
results/heldout/8x/heldout_budgets.csv (means at budgets 55 and 440, the change and its p, Ours
(best) minus each method with its p at both budgets, Ours (best)'s rank)."""

from __future__ import annotations

import csv
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
CSV = ROOT / "results" / "heldout" / "8x" / "heldout_budgets.csv"
HEAD = re.compile(r"^(?P<city>\w+) (?P<shape>S\d) \((?P<semantics>\w+)\): 55 / 440")
MEANS = re.compile(r"^(?P<a>[\d.]+|-) / (?P<b>[\d.]+|-) \((?P<c>[+-][\d.]+|-), (?P<p>[-0-9.e]+)\)$")
DIFFS = re.compile(
    r"^(?P<a>[+-][\d.]+|-) \((?P<pa>[0-9.e-]+)\) / (?P<b>[+-][\d.]+|-) \((?P<pb>[0-9.e-]+)\)$"
)


def _num(x: str, spec: str) -> str:
    return "-" if x == "" else format(float(x), spec)


def test_readme_8x_table_matches_the_csv() -> None:
    from modevolve.experiments.report_heldout import label

    with CSV.open(encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    by = {(label(r["method"]), r["city"], r["shape"], r["semantics"]): r for r in rows}
    text = README.read_text(encoding="utf-8")
    body = text[text.index("### Held-out results at 8x the budget") :]
    body = body[: body.index("\n### ", 5)]
    lines = [ln for ln in body.splitlines() if ln.startswith("|") and "---" not in ln]
    header, *table = [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]
    heads = [HEAD.match(h) for h in header[1::2]]
    cells = [(h["city"].lower(), h["shape"], h["semantics"]) for h in heads if h is not None]
    assert len(cells) == len(header[1::2])
    assert set(cells) == {(r["city"], r["shape"], r["semantics"]) for r in rows}
    *methods, rank = table
    assert len(methods) == len({r["method"] for r in rows})
    for name, *values in methods:
        for k, cell in enumerate(cells):
            row = by[(name, *cell)]
            m = MEANS.match(values[2 * k])
            assert m is not None, (name, cell, values[2 * k])
            assert m["a"] == _num(row["mean_wait_base_min"], ".2f")
            assert m["b"] == _num(row["mean_wait_8x_min"], ".2f")
            assert m["c"] == _num(row["change_8x_minus_base_min"], "+.2f")
            assert m["p"] == _num(row["p_change"], ".3g")
            if row["method"] == "ours-best":
                continue
            d = DIFFS.match(values[2 * k + 1])
            assert d is not None, (name, cell, values[2 * k + 1])
            assert d["a"] == _num(row["diff_ours_best_minus_method_base_min"], "+.2f")
            assert d["pa"] == _num(row["p_vs_ours_best_base"], ".3g")
            assert d["b"] == _num(row["diff_ours_best_minus_method_8x_min"], "+.2f")
            assert d["pb"] == _num(row["p_vs_ours_best_8x"], ".3g")
    for k, cell in enumerate(cells):
        row = by[("Ours (best)", *cell)]
        want = f"{row['ours_best_rank_base']} of {row['ranked_base']} / "
        assert rank[1 + 2 * k] == want + f"{row['ours_best_rank_8x']} of {row['ranked_8x']}"
