"""Recompute some rows of `results/`: the runs of some methods in some suites, republished into
the committed tables while every other row stays as it is.

`modevolve results --suite S --whole-suites` runs every run of the suites S instead and replaces
their sections of `report.md`, their `tables/S_*.csv` and their `figures/S_*.png`
(`republish_suites`); the other suites stay as they are.

`modevolve results --suite S --method M` runs only M's runs of the suites S (and the default
objective's, which the paired differences need) into its bench directory, reports them there,
and then replaces M's rows, and only those, in `results/tables/S_*.csv`, in the tables of
`results/report.md` (every table row naming M's label) and in results/README-tables.md; `meta.json`
(under `reruns`) and results/COMMANDS.md say which rows were recomputed, by which command, at which
commit, on what. Figures need every method's runs and are left as they were
(results/COMMANDS.md says so). A full `modevolve results` publish replaces all of this.
"""

from __future__ import annotations

import csv
import io
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from modevolve.atomic import write_json_atomic, write_text_atomic
from modevolve.errors import DataError, ModevolveError
from modevolve.experiments.publish import commands_md, write_readme_tables
from modevolve.experiments.report import report_dir
from modevolve.experiments.runner import load_sessions
from modevolve.experiments.suites import DIFF_REFERENCE, get_suite, unique_runs
from modevolve.provenance import provenance
from modevolve.registry import method_info

#: Suite kinds whose rows can be republished, and the table CSVs each writes.
ROW_KINDS = {"table": ("main", "diff_vs_default"), "heatmap": ()}


def check_rows(suites: Sequence[str], methods: Sequence[str], quick: bool = False) -> None:
    """ModevolveError unless every suite is of a kind whose rows can be republished and every
    method has runs in one of them."""
    for name in suites:
        kind = get_suite(name).kind
        if kind not in ROW_KINDS:
            raise ModevolveError(
                f"--method: suite {name!r} ({kind}) has no per-method rows to republish; "
                f"name suites of kind {' or '.join(ROW_KINDS)} (table1, table2, heatmaps)"
            )
    have = {s.method for name in suites for s in get_suite(name).runs(quick=quick)}
    unknown = [m for m in methods if m not in have]
    if unknown:
        raise ModevolveError(
            f"--method: {', '.join(unknown)} has no runs in {', '.join(suites)} "
            f"(have: {', '.join(sorted(have))})"
        )


def selected(methods: Sequence[str]) -> set[str]:
    """The methods whose runs a partial rerun of `methods` makes: they and the reference (none:
    no partial rerun, every run)."""
    return {*methods, DIFF_REFERENCE} if methods else set()


def _read_csv(path: Path) -> tuple[list[str], list[dict[str, str]]]:
    try:
        with path.open(encoding="utf-8", newline="") as fh:
            reader = csv.DictReader(fh)
            return list(reader.fieldnames or []), list(reader)
    except OSError as e:
        raise DataError(f"{path}: cannot read ({e.strerror or e})") from None


def merge_csv(committed: Path, fresh: Path, methods: Sequence[str]) -> str:
    """The text of `committed` with each row of `methods` replaced by the `fresh` row of the same
    method and scenario (same place); DataError if `fresh` lacks one or adds one."""
    header, old = _read_csv(committed)
    _, new = _read_csv(fresh)
    by_key = {(r["method"], r["scenario"]): r for r in new if r["method"] in methods}
    used = set()
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\r\n")
    w.writerow(header)
    for row in old:
        key = (row["method"], row["scenario"])
        if row["method"] in methods:
            if key not in by_key:
                raise DataError(f"{fresh}: no row for {key[0]} {key[1]} (is its run done?)")
            row = by_key[key]
            used.add(key)
        w.writerow([row.get(h, "") for h in header])
    extra = sorted(set(by_key) - used)
    if extra:
        raise DataError(f"{committed}: no row for {extra[0][0]} {extra[0][1]} to replace")
    return buf.getvalue()


def _cells(line: str) -> list[str]:
    return [c.strip() for c in line.strip().strip("|").split("|")]


def _sections(text: str) -> dict[str, list[int]]:
    """Line numbers of each `## ` section's lines, by heading."""
    out: dict[str, list[int]] = {}
    current = None
    for i, line in enumerate(text.splitlines()):
        if line.startswith("## "):
            current = line[3:].removesuffix(" (quick)")
            out[current] = []
        elif current is not None:
            out[current].append(i)
    return out


def merge_report(committed: str, fresh: str, labels: Sequence[str]) -> str:
    """`committed` report text with every table row that names one of `labels` replaced by the
    `fresh` report's row of the same section and leading cells (up to the label), without bold
    (in the fresh report, which lacks the other methods, "best" means nothing)."""
    old_lines, new_lines = committed.splitlines(), fresh.splitlines()
    old_sec, new_sec = _sections(committed), _sections(fresh)
    for heading, idx in new_sec.items():
        for i in idx:
            line = new_lines[i]
            if line.startswith("Suite `"):  # the suite's description (it says how many runs)
                old = [j for j in old_sec.get(heading, []) if old_lines[j].startswith("Suite `")]
                if len(old) == 1:
                    old_lines[old[0]] = line
                continue
            if not line.startswith("|"):
                continue
            cells = [c.replace("**", "") for c in _cells(line)]
            at = next((k for k, c in enumerate(cells) if c in labels), None)
            if at is None:
                continue
            key = cells[: at + 1]
            where = [j for j in old_sec.get(heading, []) if old_lines[j].startswith("|")]
            match = [j for j in where if _cells(old_lines[j].replace("**", ""))[: at + 1] == key]
            if len(match) != 1:
                raise DataError(f"report.md, section {heading!r}: no single row {key}")
            old_lines[match[0]] = "| " + " | ".join(cells) + " |"
    return "\n".join(old_lines) + ("\n" if committed.endswith("\n") else "")


def republish_rows(
    bench: Path,
    out: Path,
    suites: Sequence[str],
    methods: Sequence[str],
    *,
    quick: bool = False,
    command: str = "",
) -> list[Path]:
    """Replace the rows of `methods` of `suites` in `out` (module docstring) by those of the
    runs in `bench`; returns the files rewritten."""
    check_rows(suites, methods, quick)
    meta_file = out / "meta.json"
    try:
        meta: dict[str, Any] = json.loads(meta_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise DataError(f"{meta_file}: no published results to update ({e})") from None
    report = report_dir(bench)
    texts: dict[Path, str] = {}
    for name in suites:
        for table in ROW_KINDS[get_suite(name).kind]:
            rel = Path("tables") / f"{name}_{table}.csv"
            texts[out / rel] = merge_csv(out / rel, bench / rel, methods)
    labels = [method_info(m).label for m in methods]
    old_report = (out / "report.md").read_text(encoding="utf-8")
    texts[out / "report.md"] = merge_report(old_report, report.read_text(encoding="utf-8"), labels)
    for path, text in texts.items():
        write_text_atomic(path, text)
    write_readme_tables(out)
    specs = unique_runs(
        [s for name in suites for s in get_suite(name).runs(quick=quick) if s.method in methods]
    )
    sessions = [
        s for name in suites for s in load_sessions(bench, get_suite(name).manifest_name(quick))
    ]
    rerun = {
        "command": command,
        "suites": list(suites),
        "methods": list(methods),
        "runs": len(specs),
        "wall_s": round(sum(float(s.get("wall_s", 0.0)) for s in sessions), 1),
        "written_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "files": [str(p.relative_to(out)) for p in texts] + ["README-tables.md"],
        "provenance": provenance(),
    }
    meta["reruns"] = [*meta.get("reruns", []), rerun]
    write_json_atomic(meta_file, meta)
    write_text_atomic(out / "COMMANDS.md", commands_md(meta))
    return [*texts, out / "README-tables.md", meta_file, out / "COMMANDS.md"]


def _section_of(text: str, heading: str) -> tuple[int, int] | None:
    """The line range [start, end) of the `## heading` section (None when absent)."""
    lines = text.split("\n")
    start = next((i for i, ln in enumerate(lines) if ln == f"## {heading}"), None)
    if start is None:
        return None
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    return start, end


def dropwhile_blank(lines: Sequence[str]) -> list[str]:
    """`lines` without their trailing blank lines."""
    out = list(lines)
    while out and not out[-1]:
        out.pop()
    return out


def replace_sections(committed: str, fresh: str, headings: Sequence[str]) -> str:
    """`committed` with each `## heading` section replaced by `fresh`'s (DataError if either
    lacks one)."""
    old, new = committed.split("\n"), fresh.split("\n")
    for heading in headings:
        a, b = _section_of("\n".join(old), heading) or (None, None)
        c, d = _section_of("\n".join(new), heading) or (None, None)
        if a is None or b is None or c is None or d is None:
            raise DataError(f"report.md: no section {heading!r} to replace")
        body = new[c:d]
        while body and not body[-1]:
            body.pop()
        blank = len(old[a:b]) - len(list(dropwhile_blank(old[a:b])))
        old[a:b] = [*body, *[""] * blank]
    return "\n".join(old)


def republish_suites(
    bench: Path, out: Path, suites: Sequence[str], *, quick: bool = False, command: str = ""
) -> list[Path]:
    """Replace the sections, tables and figures of `suites` in `out` by those of their runs in
    `bench` (every run of the suites done there); returns the files rewritten. Its `meta.json`
    and `COMMANDS.md` (results/COMMANDS.md when `out` is results/) record it."""
    meta_file = out / "meta.json"
    try:
        meta: dict[str, Any] = json.loads(meta_file.read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise DataError(f"{meta_file}: no published results to update ({e})") from None
    report = report_dir(bench)
    files: list[Path] = []
    for name in suites:
        prefix = get_suite(name).manifest_name(quick) + "_"
        for sub in ("tables", "figures"):
            for old in (out / sub).glob(prefix + "*"):
                old.unlink()
            for made in sorted((bench / sub).glob(prefix + "*")):
                target = out / sub / made.name.replace(prefix, f"{name}_", 1)
                target.write_bytes(made.read_bytes())
                files.append(target)
    headings = [get_suite(name).title for name in suites]
    committed = (out / "report.md").read_text(encoding="utf-8")
    fresh = report.read_text(encoding="utf-8").replace(" (quick)\n", "\n")
    write_text_atomic(out / "report.md", replace_sections(committed, fresh, headings))
    sessions = [
        s for name in suites for s in load_sessions(bench, get_suite(name).manifest_name(quick))
    ]
    runs = unique_runs([s for name in suites for s in get_suite(name).runs(quick=quick)])
    rerun = {
        "command": command,
        "kind": "suites",
        "suites": list(suites),
        "methods": [],
        "runs": len(runs),
        "wall_s": round(sum(float(s.get("wall_s", 0.0)) for s in sessions), 1),
        "written_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "files": ["report.md", *(str(p.relative_to(out)) for p in files)],
        "provenance": provenance(),
    }
    meta["reruns"] = [*meta.get("reruns", []), rerun]
    write_json_atomic(meta_file, meta)
    write_text_atomic(out / "COMMANDS.md", commands_md(meta))
    return [*files, out / "report.md", meta_file, out / "COMMANDS.md"]
