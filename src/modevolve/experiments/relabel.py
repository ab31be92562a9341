"""Re-render what `results/` can be re-rendered from its own committed files, without any run:
the labels, the proposer column, the proven lower bound and the method tables.

`modevolve results --relabel` rewrites, in place:

- every `tables/*.csv`: each `label` as the method registry now names it, a last column
  `proposer` (meta.json's) where there is none, and in `table*_main.csv` the rows of the proven
  lower bound (`baselines.clairvoyant.wait_lower_bound`, one linear assignment per scenario);
- the method tables of `report.md` (Tables 1 and 2) from those CSVs, exactly as the table
  renderer draws them (references never bold, the lower bound's row, the caption naming the
  proposer), and every other table cell that held an old label;
- `results/README-tables.md`, and a note in `results/meta.json` and `results/COMMANDS.md`.

The figures need the runs' records, which `results/` does not hold: they are left as they were
(`modevolve results` re-renders them from a bench directory).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import time
from pathlib import Path
from typing import Any

from modevolve.atomic import write_json_atomic, write_text_atomic
from modevolve.errors import DataError
from modevolve.experiments import paper_values as pv
from modevolve.experiments.publish import commands_md, write_readme_tables
from modevolve.experiments.report_tables import (
    BOUND_NOTE,
    LOWER_BOUND,
    LOWER_BOUND_LABEL,
    REFERENCE_CATEGORY,
    fmt,
    md_table,
)
from modevolve.provenance import provenance
from modevolve.registry import method_info
from modevolve.scenarios import resolve_scenario

_MAIN = re.compile(r"^(?P<suite>.+)_main\.csv$")
_CAPTION = "Mean passenger wait (min); LLM-method search:"


def label_of(method: str) -> str:
    return LOWER_BOUND_LABEL if method == LOWER_BOUND else method_info(method).label


def _read(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    try:
        with path.open(encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            return list(reader.fieldnames or []), list(reader)
    except OSError as e:
        raise DataError(f"{path}: cannot read ({e.strerror or e})") from None


def _text(header: list[str], rows: list[dict[str, str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n")
    w.writerow(header)
    w.writerows([[r.get(h, "") for h in header] for r in rows])
    return buf.getvalue()


def relabel_csv(path: Path, proposer: str) -> tuple[str, dict[str, str]]:
    """The new text of one committed CSV and the labels it changed (old -> new)."""
    header, rows = _read(path)
    renamed: dict[str, str] = {}
    if "method" in header and "label" in header:
        for r in rows:
            new = label_of(r["method"])
            if r["label"] != new:
                renamed[r["label"]] = new
                r["label"] = new
    is_main = _MAIN.match(path.name) and {"city", "scenario"} <= set(header)
    if is_main and not any(r["method"] == LOWER_BOUND for r in rows):
        for city, scenario in dict.fromkeys((r["city"], r["scenario"]) for r in rows):
            rows.append(
                {
                    "city": city,
                    "method": LOWER_BOUND,
                    "label": LOWER_BOUND_LABEL,
                    "scenario": scenario,
                    "runs": "1",
                    "mean_wait_min": repr(lower_bound(city, scenario)),
                    "std": "0.0",
                    "status": "ok",
                    "paper": "",
                }
            )
    if "proposer" not in header:
        header.append("proposer")
        for r in rows:
            r["proposer"] = proposer
    return _text(header, rows), renamed


def lower_bound(city: str, scenario: str) -> float:
    """The proven lower bound (min) of a table's scenario (S1..S9, or a shape with seed 0)."""
    from modevolve.baselines.clairvoyant import wait_lower_bound

    return wait_lower_bound(resolve_scenario(city, scenario, seed=0))


def main_table(csv_text: str) -> list[str]:
    """The method table of a `table*_main.csv` as the table renderer draws it: per method its
    cells (mean, `+- sd` over several runs, the lowest non-reference mean in bold, a status in
    italics), the paper's row where it has values, the lower bound last."""
    rows = list(csv.DictReader(io.StringIO(csv_text)))
    city = rows[0]["city"]
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows if r["method"] != LOWER_BOUND))
    by = {(r["method"], r["scenario"]): r for r in rows}

    def mean(m: str, sc: str) -> float:
        r = by.get((m, sc))
        return float(r["mean_wait_min"]) if r and r["status"] == "ok" else math.inf

    ranked = [m for m in methods if not method_info(m).reference]
    best = {sc: min((mean(m, sc) for m in ranked), default=math.inf) for sc in scenarios}
    table_no = "Table 1" if city == "nyc" else "Table 2" if city == "chicago" else "paper"
    body = []
    for m in methods:
        info = method_info(m)
        cells = []
        for sc in scenarios:
            r = by[m, sc]
            if r["status"] != "ok":
                cells.append("-" if r["status"] == "-" else f"_{r['status']}_")
                continue
            text = f"{float(r['mean_wait_min']):.2f}"
            if int(r["runs"]) > 1:
                text += f" +- {float(r['std']):.2f}"
            bold = m in ranked and math.isfinite(best[sc]) and mean(m, sc) == best[sc]
            cells.append(f"**{text}**" if bold else text)
        body.append([info.category, by[m, scenarios[0]]["label"], *cells])
        paper = [pv.paper_table_value(city, m, sc) for sc in scenarios]
        if any(p is not None for p in paper):
            body.append(["", f"_paper ({table_no})_", *(f"_{fmt(p)}_" for p in paper)])
    if any((LOWER_BOUND, sc) in by for sc in scenarios):
        bounds = [fmt(float(by[LOWER_BOUND, sc]["mean_wait_min"])) for sc in scenarios]
        body.append([REFERENCE_CATEGORY, LOWER_BOUND_LABEL, *bounds])
    return md_table(["Category", "Method", *scenarios], body)


def _replace_main_tables(report: str, mains: dict[str, str], proposer: str) -> str:
    """`report` with the table after each method-table caption redrawn from its CSV text (the
    caption names its CSV) and the caption naming the proposer and what the references are."""
    lines = report.split("\n")
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        m = re.search(r"CSV: `tables/([^`]+_main\.csv)`", line)
        if line.startswith(_CAPTION) and m and m.group(1) in mains:
            head, _, _ = line.partition(" CSV: ")
            head = head.split(f"; {proposer} proposer.")[0].rstrip(".")
            out.append(f"{head}; {proposer} proposer. {BOUND_NOTE} CSV: `tables/{m.group(1)}`.")
            i += 1
            while i < len(lines) and not lines[i].startswith("|"):
                out.append(lines[i])
                i += 1
            while i < len(lines) and lines[i].startswith("|"):
                i += 1
            out.extend(main_table(mains[m.group(1)]))
            continue
        out.append(line)
        i += 1
    return "\n".join(out)


def _rename_cells(text: str, renamed: dict[str, str]) -> str:
    """Every markdown table cell that is exactly an old label, renamed."""
    out = []
    for line in text.split("\n"):
        if line.startswith("|"):
            cells = line.split("|")
            for k, c in enumerate(cells):
                bare = c.strip().replace("**", "")
                if bare in renamed:
                    cells[k] = c.replace(bare, renamed[bare])
            line = "|".join(cells)
        out.append(line)
    return "\n".join(out)


def relabel_results(out: Path, command: str = "") -> list[Path]:
    """Rewrite `out` (a committed results/ folder) as the module docstring says; returns the
    files rewritten."""
    meta_file = out / "meta.json"
    try:
        meta: dict[str, Any] = json.loads(meta_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise DataError(f"{meta_file}: no published results to relabel ({e})") from None
    proposer = str(meta.get("proposer") or "offline")
    renamed: dict[str, str] = {}
    mains: dict[str, str] = {}
    written: list[Path] = []
    for path in sorted((out / "tables").glob("*.csv")):
        text, changed = relabel_csv(path, proposer)
        renamed.update(changed)
        if _MAIN.match(path.name):
            mains[path.name] = text
        write_text_atomic(path, text)
        written.append(path)
    report = out / "report.md"
    text = _replace_main_tables(report.read_text(encoding="utf-8"), mains, proposer)
    write_text_atomic(report, _rename_cells(text, renamed))
    write_readme_tables(out)
    meta["relabels"] = [
        *meta.get("relabels", []),
        {
            "command": command,
            "written_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "renamed": renamed,
            "provenance": provenance(),
        },
    ]
    write_json_atomic(meta_file, meta)
    write_text_atomic(out / "COMMANDS.md", commands_md(meta))
    return [*written, report, out / "README-tables.md", meta_file, out / "COMMANDS.md"]
