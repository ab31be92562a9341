"""README's Results section says what `results/` holds: every number of its Tables 1 and 2
equals the committed CSV (mean, sd over runs, the paper's value), and the links resolve."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
RESULTS = ROOT / "results"
CELL = re.compile(
    r"^(?:\*\*)?(?P<mean>\d+\.\d\d)(?: ± (?P<sd>\d+\.\d\d))?(?:\*\*)?"
    r"(?: \((?P<paper>\d+\.\d\d)\))?$"
)


def _section(text: str, heading: str) -> str:
    """From `heading` to the next heading of the same or a higher level."""
    start = text.index(heading + "\n") if heading + "\n" in text else text.index(heading)
    level = len(heading) - len(heading.lstrip("#"))
    body = text[start + len(heading) :]
    nxt = re.search(rf"^#{{1,{level}}} ", body, flags=re.M)
    return heading + body[: nxt.start() if nxt else len(body)]


def _table(section: str) -> list[list[str]]:
    lines = [ln for ln in section.splitlines() if ln.startswith("|")]
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in lines if "---" not in ln]


def _csv(name: str) -> dict[tuple[str, str], dict[str, str]]:
    with (RESULTS / "tables" / name).open(encoding="utf-8", newline="") as fh:
        return {(r["label"], r["scenario"]): r for r in csv.DictReader(fh)}


@pytest.mark.parametrize(
    ("heading", "csv_name"),
    [("### Table 1", "table1_main.csv"), ("### Table 2", "table2_main.csv")],
)
def test_readme_tables_match_the_committed_csv(heading: str, csv_name: str) -> None:
    text = README.read_text(encoding="utf-8")
    results = _section(text, "## Results")
    rows = _table(_section(results, heading))
    header, body = rows[0], rows[1:]
    assert header[1:] == [f"S{k}" for k in range(1, 10)]
    want = _csv(csv_name)
    assert len(body) >= 10
    checked = 0
    for label, *cells in body:
        for sc, cell in zip(header[1:], cells, strict=True):
            row = want[label, sc]
            m = CELL.match(cell)
            assert m is not None, f"{label} {sc}: {cell!r}"
            assert row["status"] == "ok"
            assert m["mean"] == f"{float(row['mean_wait_min']):.2f}", (label, sc)
            if int(row["runs"]) > 1:
                assert m["sd"] == f"{float(row['std']):.2f}", (label, sc)
            else:
                assert m["sd"] is None
            if row["paper"]:
                assert m["paper"] == f"{float(row['paper']):.2f}", (label, sc)
            else:
                assert m["paper"] is None
            checked += 1
    assert checked == 9 * len(body)


def test_readme_results_links_resolve() -> None:
    results = _section(README.read_text(encoding="utf-8"), "## Results")
    links = re.findall(r"\]\((results/[^)#]+)", results)
    assert any(link.endswith("report.md") for link in links)
    for link in links:
        assert (ROOT / link).exists(), link


def test_results_report_figures_exist() -> None:
    report = (RESULTS / "report.md").read_text(encoding="utf-8")
    figures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", report)
    assert len(figures) >= 10
    for fig in figures:
        assert (RESULTS / fig).is_file(), fig
