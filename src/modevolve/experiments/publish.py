"""`modevolve results`: every suite at its full budget into one bench directory, then the
committed `results/` folder (report, CSV tables, PNG figures, commands, provenance, wall times).

The bench directory holds the runs and resumes: a second call skips every finished run, so a
budget that does not fit in one sitting is finished over several. `results/` holds no run data,
only what a reader needs; `meta.json` says which package version and commit made it, on what
machine, and how long each suite took (summed over its sessions).
"""

from __future__ import annotations

import csv
import os
import platform
import shutil
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modevolve import __version__
from modevolve.atomic import write_json_atomic, write_text_atomic
from modevolve.errors import ModevolveError
from modevolve.evolve.executor import Executor
from modevolve.experiments.report import report_dir
from modevolve.experiments.report_tables import md_table
from modevolve.experiments.runner import (
    SuiteOutcome,
    load_result,
    load_sessions,
    run_suite,
    source_commit,
)
from modevolve.experiments.suites import SUITES, TABLE_METHODS, get_suite, unique_runs

#: The suites of `results/`, in the order they run (the tables first: later suites reuse runs).
RESULT_SUITES = (
    "table1",
    "table2",
    "heatmaps",
    "prompt-composition",
    "query-mechanism",
    "hmcr-par",
    "temperature",
    "seeds",
    "transfer",
)
DEFAULT_BENCH = Path("runs/results")
DEFAULT_OUT = Path("results")


@dataclass(frozen=True)
class SuiteTime:
    """One suite's runs and the sessions that ran them (`runner.record_session`); a suite
    resumed over several sessions took the sum of their wall times."""

    suite: str
    runs: int
    sessions: tuple[dict[str, Any], ...]

    @property
    def wall_s(self) -> float:
        return sum(float(s.get("wall_s", 0.0)) for s in self.sessions)

    @property
    def workers(self) -> tuple[int, ...]:
        return tuple(sorted({int(s.get("workers", 1)) for s in self.sessions}))

    @property
    def commits(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(str(s.get("commit")) for s in self.sessions))


def suite_times(
    bench: Path, suites: Sequence[str] = RESULT_SUITES, quick: bool = False
) -> list[SuiteTime]:
    out = []
    for name in suites:
        suite = get_suite(name)
        runs = len(unique_runs(suite.runs(quick=quick)))
        out.append(SuiteTime(name, runs, tuple(load_sessions(bench, suite.manifest_name(quick)))))
    return out


def run_all(
    bench: Path,
    executor: Executor,
    suites: Sequence[str] = RESULT_SUITES,
    *,
    quick: bool = False,
    progress: bool = True,
    on_suite: Callable[[str, SuiteOutcome], None] | None = None,
) -> dict[str, SuiteOutcome]:
    """Run what each suite still lacks in `bench` (full budget unless `quick`; offline
    proposer)."""
    unknown = [s for s in suites if s not in SUITES]
    if unknown:
        raise ModevolveError(f"unknown suite(s) {', '.join(unknown)}; have {', '.join(SUITES)}")
    outcomes = {}
    for name in suites:
        outcome = run_suite(name, bench, executor, quick=quick, progress=progress)
        outcomes[name] = outcome
        if on_suite is not None:
            on_suite(name, outcome)
    return outcomes


def _status_counts(bench: Path, name: str, quick: bool) -> dict[str, int]:
    counts: dict[str, int] = {}
    for spec in unique_runs(get_suite(name).runs(quick=quick)):
        r = load_result(bench, spec.run_id)
        status = r["status"] if r is not None else "not run"
        counts[status] = counts.get(status, 0) + 1
    return counts


COMMANDS = (
    "make results   # installs the `rl` extra if it can, then: modevolve results",
    "# resumable: after a stop, the same command skips every finished run",
    "# the same, suite by suite: modevolve bench SUITE --out runs/results --no-report",
    "# then: modevolve results --no-run   (publish what is done)",
    "# on more machines: modevolve results --executor ray --ray-address HOST:PORT",
)


def publish(
    bench: Path, out: Path, suites: Sequence[str] = RESULT_SUITES, quick: bool = False
) -> Path:
    """Write `out/`: report.md, tables/*.csv, figures/*.png (from `report_dir(bench)`),
    meta.json (version, commit, machine, wall time per suite), results/COMMANDS.md (how it was
    made) and README-tables.md (README's Tables 1 and 2)."""
    for sub in ("tables", "figures"):  # no figure of an earlier report survives
        shutil.rmtree(bench / sub, ignore_errors=True)
    report = report_dir(bench)
    out.mkdir(parents=True, exist_ok=True)
    for sub in ("tables", "figures"):
        shutil.rmtree(out / sub, ignore_errors=True)
        if (bench / sub).is_dir():
            shutil.copytree(bench / sub, out / sub)
    times = suite_times(bench, suites, quick)
    total = sum(t.wall_s for t in times)
    n_unique = len(unique_runs([r for name in suites for r in get_suite(name).runs(quick=quick)]))
    meta: dict[str, Any] = {
        "package_version": __version__,
        "commit": source_commit(),
        "written_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "proposer": "offline",
        "budget": "quick" if quick else "full",
        "suites": {
            t.suite: {
                "runs": t.runs,
                "status": _status_counts(bench, t.suite, quick),
                "wall_s": round(t.wall_s, 1),
                "sessions": len(t.sessions),
                "workers": list(t.workers),
                "commits": list(t.commits),
            }
            for t in times
        },
        "unique_runs": n_unique,
        "total_wall_s": round(total, 1),
    }
    write_json_atomic(out / "meta.json", meta)
    rows = [
        [
            f"`{t.suite}`",
            str(t.runs),
            f"{t.wall_s / 60:.1f}",
            str(len(t.sessions)),
            ", ".join(f"`{c[:10]}`" for c in t.commits) or "-",
        ]
        for t in times
    ]
    rows.append(["all (distinct runs)", str(n_unique), f"{total / 60:.1f}", "", ""])
    commands = [
        "# How `results/` was made",
        "",
        f"Published by modevolve {__version__} at commit `{meta['commit'] or 'unknown'}`, "
        f"{meta['cpu_count']} CPU cores ({meta['platform']}), Python {meta['python']}, "
        "offline proposer (no LLM).",
        "",
        "```",
        *COMMANDS,
        "```",
        "",
        "Wall time per suite (summed over the sessions that ran it; suites share runs, and a "
        "suite only pays for the runs an earlier one has not made; heatmaps reuse the tables' "
        "S9 runs). A run's result does not depend on the commit that made it as long as "
        "`tests/test_regression_pins.py` passes (it pins the demo, a replay and the quick "
        "table1 runs):",
        "",
        *md_table(["suite", "runs", "wall (min)", "sessions", "commit of the runs"], rows),
        "",
    ]
    write_text_atomic(out / "COMMANDS.md", "\n".join(commands))
    text = report.read_text(encoding="utf-8").replace(f"`{bench}`", f"`{DEFAULT_BENCH}`")
    header = (
        "Made by `make results` (see [COMMANDS.md](COMMANDS.md) for the commands, the commit "
        "and the wall time of each suite).\n\n"
    )
    write_text_atomic(out / "report.md", text.replace("\n\n", "\n\n" + header, 1))
    tables = [
        f"### {name}\n\n" + "\n".join(readme_table(path)) + "\n"
        for name, path in (
            ("Table 1: New York", out / "tables" / "table1_main.csv"),
            ("Table 2: Chicago", out / "tables" / "table2_main.csv"),
        )
        if path.is_file()
    ]
    if tables:  # what README's Results section shows (tests/test_results_readme.py checks it)
        write_text_atomic(out / "README-tables.md", "\n".join(tables))
    return out / "report.md"


#: README's Tables 1 and 2: the paper's rows, then ours beyond the paper (greedy only in
#: results/report.md).
README_METHODS = tuple(m for m in TABLE_METHODS if m != "greedy")


#: Methods shown for reference, never "best": the clairvoyant planner knows the future.
REFERENCE_METHODS = ("clairvoyant",)


def readme_table(csv_path: Path, methods: Sequence[str] = README_METHODS) -> list[str]:
    """The markdown table README shows for a `table*_main.csv`: per method and scenario
    `mean ± sd` over runs (sd only for repeated runs), the paper's value in parentheses and the
    lowest mean of each scenario (the clairvoyant reference aside) in bold."""
    with csv_path.open(encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    by = {(r["method"], r["scenario"]): r for r in rows}
    best = {
        sc: min(
            (
                float(by[m, sc]["mean_wait_min"])
                for m in methods
                if m not in REFERENCE_METHODS and by.get((m, sc), {}).get("status") == "ok"
            ),
            default=None,
        )
        for sc in scenarios
    }
    body = []
    for m in methods:
        cells = []
        label = next((r["label"] for r in rows if r["method"] == m), m)
        for sc in scenarios:
            r = by.get((m, sc))
            if r is None or r["status"] != "ok":
                cells.append(r["status"] if r else "-")
                continue
            text = f"{float(r['mean_wait_min']):.2f}"
            if int(r["runs"]) > 1:
                text += f" ± {float(r['std']):.2f}"
            if m not in REFERENCE_METHODS and float(r["mean_wait_min"]) == best[sc]:
                text = f"**{text}**"
            if r["paper"]:
                text += f" ({float(r['paper']):.2f})"
            cells.append(text)
        body.append([label, *cells])
    return md_table(["Method", *scenarios], body)
