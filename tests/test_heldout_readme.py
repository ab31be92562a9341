"""README's "Held-out results" table equals the committed results/heldout/heldout.csv (mean,
95% interval and Wilcoxon p of every method and cell)."""

from __future__ import annotations

import csv
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
CSV = ROOT / "results" / "heldout" / "heldout.csv"
CELL = re.compile(r"^(?P<m>\d+\.\d\d) \[(?P<lo>-?\d+\.\d\d), (?P<hi>-?\d+\.\d\d)\]$")
HEAD = re.compile(r"^(?P<city>\w+) (?P<shape>S\d) \((?P<semantics>\w+)\)$")
PAIRED = re.compile(r"^(?P<d>[+-]\d+\.\d\d) \((?P<p>[0-9.e-]+)\)$")


def _readme_table() -> list[list[str]]:
    text = README.read_text(encoding="utf-8")
    body = text[text.index("### Held-out results") :]
    body = body[: body.index("\n### ", 5)]
    lines = [ln for ln in body.splitlines() if ln.startswith("|") and "---" not in ln]
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in lines]


def test_readme_heldout_table_matches_the_csv() -> None:
    from modevolve.experiments.report_heldout import label

    with CSV.open(encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    by = {(label(r["method"]), r["city"], r["shape"], r["semantics"]): r for r in rows}
    header, *body = _readme_table()
    heads = [HEAD.match(h) for h in header[1::2]]
    cells = [(h["city"].lower(), h["shape"], h["semantics"]) for h in heads if h is not None]
    assert len(cells) == len(header[1::2])
    assert set(cells) == {(r["city"], r["shape"], r["semantics"]) for r in rows}
    assert len(body) == len({label(r["method"]) for r in rows})
    for name, *values in body:
        for k, cell in enumerate(cells):
            text, p = values[2 * k], values[2 * k + 1]
            row = by.get((name, *cell))
            if row is None:
                assert text == "-"
                continue
            m = CELL.match(text)
            assert m is not None, (name, cell, text)
            assert m["m"] == f"{float(row['mean_wait_min']):.2f}"
            assert m["lo"] == f"{float(row['ci95_low']):.2f}"
            assert m["hi"] == f"{float(row['ci95_high']):.2f}"
            want = row["p_wilcoxon_vs_ours_best"]
            if not want:
                assert p == "-"
                continue
            got = PAIRED.match(p)
            assert got is not None, (name, cell, p)
            assert got["p"] == f"{float(want):.3g}", (name, cell)
            assert got["d"] == f"{float(row['diff_ours_best_minus_method_min']):+.2f}"
