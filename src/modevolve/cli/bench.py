"""`modevolve bench SUITE --out DIR`: run a suite of experiments (resumable) and report it."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from modevolve.cli.common import check_output_dir, preflight_llm, rerun_command
from modevolve.cli.errors import fail
from modevolve.cli.options import (
    ExecutorOpt,
    LLMConfigOpt,
    ProposerOpt,
    RayAddressOpt,
    WorkersOpt,
)
from modevolve.errors import ModevolveError
from modevolve.evolve.executor import Executor, LocalExecutor
from modevolve.experiments.ray_executor import RayExecutor
from modevolve.experiments.report import report_dir
from modevolve.experiments.runner import RunOptions, SuiteOutcome, run_suite
from modevolve.experiments.suites import SUITES, RunFilter, get_suite, heldout_at, unique_runs
from modevolve.llm import load_settings

console = Console()
EXECUTORS = ("local", "serial", "ray")


def _list_suites() -> None:

    table = Table(title="modevolve bench suites")
    for col in ("suite", "runs", "quick runs", "what", "quick budget"):
        table.add_column(col, overflow="fold")
    for name, s in SUITES.items():
        full, quick = len(unique_runs(s.runs())), len(unique_runs(s.runs(quick=True)))
        table.add_row(name, str(full), str(quick), escape(s.description), escape(s.quick_note))
    console.print(table)


def bench_cmd(
    suite: Annotated[
        str | None, typer.Argument(help="Suite name (see --list), e.g. table1.")
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Bench directory.")] = Path("runs/bench"),
    quick: Annotated[
        bool, typer.Option(help="Reduced budget (minutes on a laptop); see --list.")
    ] = False,
    executor: ExecutorOpt = "local",
    workers: WorkersOpt = 0,
    ray_address: RayAddressOpt = None,
    list_suites: Annotated[
        bool, typer.Option("--list", help="List the suites and their budgets, then exit.")
    ] = False,
    proposer: ProposerOpt = "offline",
    llm_config: LLMConfigOpt = None,
    inner_workers: Annotated[
        int, typer.Option(help="Parallel evaluations inside one evolution (1: serial).")
    ] = 1,
    retry_failed: Annotated[
        bool, typer.Option(help="Run again the runs whose result is an error.")
    ] = False,
    report: Annotated[bool, typer.Option(help="Write DIR/report.md when done.")] = True,
    method: Annotated[
        list[str] | None,
        typer.Option(
            help="Only this method's runs (repeatable; run r of a learned baseline or search "
            "is its --seed r)."
        ),
    ] = None,
    scenario: Annotated[
        list[str] | None,
        typer.Option(
            "--scenario",
            "-s",
            help="Only the runs on this scenario (repeatable; S1..S9 or a shape).",
        ),
    ] = None,
    city: Annotated[
        list[str] | None,
        typer.Option("--city", "-c", help="Only the runs in this city (repeatable)."),
    ] = None,
    rerun: Annotated[
        bool,
        typer.Option(help="Run the selected runs again even when done (an evolution afresh)."),
    ] = False,
    budget: Annotated[
        int | None,
        typer.Option(
            help="heldout only: every search at this budget (simulations of one training "
            "instance; suite heldout-b<N>, reported beside the budget-55 runs; heldout-8x is "
            "--budget 440)."
        ),
    ] = None,
) -> None:
    """Run an experiment suite (the paper's tables, ablations, studies); skip what is done.

    `--method`, `--scenario` and `--city` select the runs of one cell (a run that a selected
    transfer replays is run too when it has no result); `--rerun` runs them again. Run r of a
    search or a learned baseline is `modevolve simulate --method M --seed r` on the same
    scenario (its search or training seed)."""
    if list_suites:
        _list_suites()
        return
    if suite is None:
        raise ModevolveError("name a suite (modevolve bench --list shows them)")

    spec = get_suite(suite)
    if budget is not None:
        if suite != "heldout":
            raise ModevolveError(f"--budget: only the heldout suite takes a budget, not {suite}")
        spec = heldout_at(budget)
    chosen = RunFilter.of(method or (), scenario or (), city or ())
    chosen.check(spec.name, spec.runs(quick=quick, proposer=proposer))
    check_output_dir(out, "--out")
    if proposer == "llm":
        _preflight_llm(llm_config)
    ex = make_executor(executor, workers, ray_address)
    console.print(
        f"[bold]{escape(spec.title)}[/bold]{' (quick)' if quick else ''} -> {escape(str(out))} "
        f"({executor}, {ex.workers} workers)"
    )
    try:
        outcome = run_suite(
            spec,
            out,
            ex,
            quick=quick,
            proposer=proposer,
            retry_failed=retry_failed,
            only=chosen if chosen.active else None,
            rerun=rerun,
            options=RunOptions(
                inner_workers=inner_workers, llm_config=str(llm_config) if llm_config else None
            ),
        )
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"interrupted; finished runs are kept in {out / 'runs'}; continue with: "
            f"{rerun_command('')} (finished runs are skipped)"
        ) from None
    finally:
        ex.close()
    print_outcome(outcome)
    if report:
        path = report_dir(out)
        console.print(escape(f"wrote {path}"))
    if outcome.count("error"):
        raise fail(
            f"{outcome.count('error')} runs failed (see above and {out / 'runs'}); "
            "rerun with --retry-failed once fixed"
        )


def make_executor(executor: str, workers: int, ray_address: str | None) -> Executor:
    """The executor of `--executor local|serial|ray` with `--workers` (0: one per core)."""

    if executor not in EXECUTORS:
        raise ModevolveError(f"--executor must be one of {', '.join(EXECUTORS)}, got {executor!r}")
    if executor == "ray":
        return RayExecutor(address=ray_address, workers=workers)
    if executor == "serial":
        return LocalExecutor("serial", 1)
    return LocalExecutor("process", workers)


def print_outcome(outcome: SuiteOutcome) -> None:
    """What a suite's call did, and why each run without a result has none."""
    console.print(
        f"{len(outcome.executed)} runs executed, {len(outcome.skipped)} already done; "
        f"ok {outcome.count('ok')}, missing {outcome.count('missing')}, "
        f"error {outcome.count('error')}; {outcome.wall_s:.1f} s"
    )
    for status in ("missing", "error"):
        for why, n in sorted(outcome.reasons(status).items(), key=lambda kv: -kv[1]):
            runs = f"{n} run{'s' if n > 1 else ''}"
            console.print(escape(f"  {status} ({runs}): {why}"), soft_wrap=True)


def _preflight_llm(llm_config: Path | None) -> None:
    """`--proposer llm`: the endpoint must be configured and answer before any run starts."""

    settings = load_settings(config_file=llm_config)
    if not settings.configured():
        raise ModevolveError(
            "--proposer llm: no endpoint configured; set MODEVOLVE_LLM_BASE_URL and "
            "MODEVOLVE_LLM_MODEL (or an [llm] table in --llm-config); see `modevolve llm ping`"
        )
    preflight_llm(settings)
