"""The stored paper values equal the LaTeX tables of the paper (when the paper is present)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from modevolve.experiments.paper_values import TABLE1, TABLE2, paper_table_value

PAPER = (
    Path(__file__).resolve().parents[3] / "shared/paper/hierarchical-llm-objective-evolution.tex"
)
ORDER = (
    "distance",
    "distance-utilization",
    "temporal-utilization",
    "default",
    "rl-seq",
    "full-rl",
    "funsearch",
    "eoh",
    "ours",
)


def _rows(tex: str, label: str) -> list[tuple[float, ...]]:
    start = tex.index(rf"\label{{{label}}}")
    body = tex[start : tex.index(r"\bottomrule", start)]
    out = []
    for line in body.splitlines():
        clean = re.sub(r"\\cite\{[^}]*\}", "", line).replace(r"\bf{", "").replace("}", "")
        nums = re.findall(r"(?<![\w.])(\d+\.\d+)", clean)
        if len(nums) == 9:
            out.append(tuple(float(x) for x in nums))
    return out


@pytest.mark.skipif(not PAPER.is_file(), reason="the paper's LaTeX source is not available")
@pytest.mark.parametrize(
    ("label", "table"), [("tab:performanceNYC", TABLE1), ("tab:performanceCHG", TABLE2)]
)
def test_tables_match_latex(label: str, table: dict) -> None:
    rows = _rows(PAPER.read_text(encoding="utf-8"), label)
    assert len(rows) == len(ORDER)
    assert {m: rows[k] for k, m in enumerate(ORDER)} == table


def test_lookup() -> None:
    assert paper_table_value("nyc", "ours", "S9") == 4.01
    assert paper_table_value("chicago", "distance", "S8") == 145.14
    assert paper_table_value("nyc", "greedy", "S1") is None
