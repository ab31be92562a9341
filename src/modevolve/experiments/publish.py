"""`modevolve results`: every suite at its full budget into one bench directory, then the
committed `results/` folder (report, CSV tables, PNG figures, commands, provenance, wall times).

The bench directory holds the runs and resumes: a second call skips every finished run, so a
budget that does not fit in one sitting is finished over several. `results/` holds no run data,
only what a reader needs; `meta.json` says which package version and commit made it, on what
machine, and how long each suite took (summed over its sessions).
"""

from __future__ import annotations

import csv
import json
import os
import platform
import shutil
import time
from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modevolve import __version__
from modevolve.atomic import write_json_atomic, write_text_atomic
from modevolve.errors import ModevolveError
from modevolve.evolve.executor import Executor
from modevolve.experiments.report import report_dir
from modevolve.experiments.report_tables import LOWER_BOUND, md_table
from modevolve.experiments.runner import SuiteOutcome, load_result, load_sessions, run_suite
from modevolve.experiments.suites import PAPER_TABLE_METHODS, SUITES, get_suite, unique_runs
from modevolve.provenance import provenance, source_commit
from modevolve.registry import method_info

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
    methods: Collection[str] = (),
) -> dict[str, SuiteOutcome]:
    """Run what each suite still lacks in `bench` (full budget unless `quick`; offline
    proposer); only the runs of `methods` when given."""
    unknown = [s for s in suites if s not in SUITES]
    if unknown:
        raise ModevolveError(f"unknown suite(s) {', '.join(unknown)}; have {', '.join(SUITES)}")
    outcomes = {}
    for name in suites:
        only = (lambda s: s.method in methods) if methods else None
        outcome = run_suite(name, bench, executor, quick=quick, progress=progress, only=only)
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
    "# only some rows, e.g. the learned baselines (run r of a method is its --seed r), into a",
    "# fresh bench dir; the other rows of results/ stay (see 'Rows recomputed since' below):",
    "# modevolve results --suite table1 --suite table2 --suite heatmaps \\",
    "#     --method full-rl --method rl-seq --bench runs/rerun",
)


def publish(
    bench: Path, out: Path, suites: Sequence[str] = RESULT_SUITES, quick: bool = False
) -> Path:
    """Write `out/`: report.md, tables/*.csv, figures/*.png (from `report_dir(bench)`),
    meta.json (version, commit, machine, wall time per suite), results/COMMANDS.md (how it was
    made) and results/README-tables.md (README's Tables 1 and 2)."""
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
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "provenance": provenance(),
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
    write_text_atomic(out / "COMMANDS.md", commands_md(meta))
    text = report.read_text(encoding="utf-8").replace(f"`{bench}`", f"`{DEFAULT_BENCH}`")
    header = (
        "Made by `make results` (see [COMMANDS.md](COMMANDS.md) for the commands, the commit "
        "and the wall time of each suite).\n\n"
    )
    write_text_atomic(out / "report.md", text.replace("\n\n", "\n\n" + header, 1))
    write_readme_tables(out)
    return out / "report.md"


def write_readme_tables(out: Path) -> None:
    """`results/README-tables.md` (`out` is `results/`): what README's Results section shows
    (tests/test_results_readme.py checks it), from `out/tables/table{1,2}_main.csv`."""
    proposer = _proposer_of(out)
    tables = [
        f"### {name} ({proposer} proposer)\n\n" + "\n".join(readme_table(path)) + "\n"
        for name, path in (
            ("Table 1: New York", out / "tables" / "table1_main.csv"),
            ("Table 2: Chicago", out / "tables" / "table2_main.csv"),
        )
        if path.is_file()
    ]
    if tables:
        write_text_atomic(out / "README-tables.md", "\n".join(tables))


def _proposer_of(out: Path) -> str:
    """Who wrote the published objectives (`meta.json`'s proposer; offline when unsaid)."""
    try:
        meta = json.loads((out / "meta.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return "offline"
    return str(meta.get("proposer") or "offline") if isinstance(meta, dict) else "offline"


#: What `tests/test_regression_pins.py` does and does not guarantee (results/COMMANDS.md).
PINS_NOTE = """\
What the regression pins guarantee. `tests/test_regression_pins.py` (part of `make test`) runs,
on the machine that runs the tests and from an empty trained-baseline cache, the demo (NYC S2,
offline proposer, population 5 x 10 iterations), the replay of its best objective, and every run
of `modevolve bench table1 --quick` (NYC S1, S5 and S9: every table method, run 0; the LLM
methods at population 3 x 2, Full RL and RL-Seq trained at their default settings with seed 0),
and requires each run's status, mean, total and maximum wait, served passengers and decisions to
equal the pinned values exactly. So the code those runs pass through (simulator, scenarios,
level-1 solver, level-2 sequencing, objectives, offline proposer, harmony search, Full RL and
RL-Seq training and dispatch) gives the same numbers as when the pins were written.

What they do not guarantee: the full-budget runs behind these tables (other scenarios, Chicago,
runs 1 and 2, population 5 x 10 searches, the other suites) are not re-run by `make test`; a
change that only moves them passes. The pins hold on the machine that runs them: that another
machine gives the same numbers rests on the argument of docs/reproducibility.md (learned
baselines on grids, decisions on integers) and on CI running the pins there. And a table is only
as recent as the commit that made its runs (listed below; `meta.json` has the library versions
and SIMD level of the machine): rows made before a change are not remade by it.
"""


def commands_md(meta: dict[str, Any]) -> str:
    """`results/COMMANDS.md` from `meta` (what `meta.json` holds): how `results/` was made, on
    what, what the pins guarantee, the wall time per suite and every partial rerun since."""
    rows = [
        [
            f"`{name}`",
            str(t["runs"]),
            f"{float(t['wall_s']) / 60:.1f}",
            str(t["sessions"]),
            ", ".join(f"`{c[:10]}`" for c in t["commits"]) or "-",
        ]
        for name, t in meta["suites"].items()
    ]
    total = float(meta["total_wall_s"])
    rows.append(["all (distinct runs)", str(meta["unique_runs"]), f"{total / 60:.1f}", "", ""])
    prov = meta.get("provenance") or {}
    libs = ", ".join(f"{k} {prov.get(k)}" for k in ("numpy", "scipy", "highspy", "torch"))
    machine = f"{meta['cpu_count']} CPU cores ({meta['platform']}), Python {meta['python']}"
    lines = [
        "# How `results/` was made",
        "",
        f"Published by modevolve {meta['package_version']} at commit "
        f"`{meta['commit'] or 'unknown'}`, {machine}"
        + (f", {libs}, SIMD {_simd_text(prov)}" if prov else "")
        + ", offline proposer (no LLM).",
        "",
        "```",
        *COMMANDS,
        "```",
        "",
        PINS_NOTE,
        "Wall time per suite (summed over the sessions that ran it; suites share runs, and a "
        "suite only pays for the runs an earlier one has not made; heatmaps reuse the tables' "
        "S9 runs):",
        "",
        *md_table(["suite", "runs", "wall (min)", "sessions", "commit of the runs"], rows),
        "",
    ]
    reruns = meta.get("reruns") or []
    if reruns:
        lines += ["## Rows recomputed since", ""]
        for r in reruns:
            p = r["provenance"]
            if r.get("kind") == "suites":
                lines.append(
                    f"- `{r['command']}` at commit `{p['commit'] or 'unknown'}` "
                    f"({r['written_at']}; {r['runs']} runs, {float(r['wall_s']) / 60:.1f} min; "
                    f"Python {p['python']}): every run of {', '.join(r['suites'])}, whose "
                    "sections of report.md, tables and figures were replaced: "
                    + ", ".join(f"`{f}`" for f in r["files"])
                    + "."
                )
                continue
            lines += [
                f"- `{r['command']}` at commit `{p['commit'] or 'unknown'}` ({r['written_at']}; "
                f"{r['runs']} runs, {float(r['wall_s']) / 60:.1f} min; Python {p['python']}, "
                + ", ".join(f"{k} {p.get(k)}" for k in ("numpy", "scipy", "highspy", "torch"))
                + f", SIMD {_simd_text(p)}): the rows of {', '.join(r['methods'])} in "
                + ", ".join(f"`{f}`" for f in r["files"])
                + ". The other rows, and the figures, are from the publish above.",
            ]
        lines.append("")
    relabels = meta.get("relabels") or []
    if relabels:
        lines += ["## Re-rendered since (no run)", ""]
        for r in relabels:
            p = r["provenance"]
            names = ", ".join(f"{a!r} -> {b!r}" for a, b in r.get("renamed", {}).items())
            lines.append(
                f"- `{r['command'] or 'modevolve results --relabel'}` at commit "
                f"`{p['commit'] or 'unknown'}` ({r['written_at']}): the labels "
                f"({names or 'unchanged'}), the `proposer` column of every CSV, the lower "
                "bound's rows and the method tables of report.md, from the committed CSVs "
                "(`modevolve.experiments.relabel`); no number of a run changed. The figures "
                "are from the publish above."
            )
        lines.append("")
    return "\n".join(lines)


def _simd_text(prov: dict[str, Any]) -> str:
    simd = prov.get("simd") or {}
    return "+".join([*simd.get("numpy_baseline", []), *simd.get("numpy_dispatch", [])]) or "?"


#: README's Tables 1 and 2: the paper's rows, then ours beyond the paper (greedy only in
#: results/report.md).
README_METHODS = (
    *PAPER_TABLE_METHODS,
    "ours-best",
    "insertion",
    "first-job-wait",
    "clairvoyant",
    LOWER_BOUND,
)


def readme_table(csv_path: Path, methods: Sequence[str] = README_METHODS) -> list[str]:
    """The markdown table README shows for a `table*_main.csv`: per method and scenario
    `mean ± sd` over runs (sd only for repeated runs), the paper's value in parentheses and the
    lowest mean of each scenario (the clairvoyant reference aside) in bold."""
    with csv_path.open(encoding="utf-8", newline="") as fh:
        rows = list(csv.DictReader(fh))
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    by = {(r["method"], r["scenario"]): r for r in rows}
    # a reference (`Method.reference`: the clairvoyant planner knows the future) and the lower
    # bound are never "best"
    ranked = [m for m in methods if not method_info(m).reference and m != LOWER_BOUND]
    best = {
        sc: min(
            (
                float(by[m, sc]["mean_wait_min"])
                for m in ranked
                if by.get((m, sc), {}).get("status") == "ok"
            ),
            default=None,
        )
        for sc in scenarios
    }
    body = []
    for m in methods:
        cells = []
        label = next((r["label"] for r in rows if r["method"] == m), None)
        if label is None:
            continue  # not in this table (an older CSV without the lower bound's rows)
        for sc in scenarios:
            r = by.get((m, sc))
            if r is None or r["status"] != "ok":
                cells.append(r["status"] if r else "-")
                continue
            text = f"{float(r['mean_wait_min']):.2f}"
            if int(r["runs"]) > 1:
                text += f" ± {float(r['std']):.2f}"
            if m in ranked and float(r["mean_wait_min"]) == best[sc]:
                text = f"**{text}**"
            if r["paper"]:
                text += f" ({float(r['paper']):.2f})"
            cells.append(text)
        body.append([label, *cells])
    return md_table(["Method", *scenarios], body)
