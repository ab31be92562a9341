"""`modevolve results`: every suite at its full budget (resumable), then the `results/` folder."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape

from modevolve.cli.bench import make_executor, print_outcome
from modevolve.cli.common import check_output_dir, rerun_command
from modevolve.cli.options import ExecutorOpt, RayAddressOpt, WorkersOpt
from modevolve.errors import ModevolveError
from modevolve.experiments.publish import RESULT_SUITES, publish, run_all, suite_times
from modevolve.experiments.republish import (
    check_rows,
    republish_rows,
    republish_suites,
    selected,
)
from modevolve.experiments.runner import SuiteOutcome

console = Console()


def results_cmd(
    bench: Annotated[
        Path, typer.Option(help="Bench directory of the runs (resumed; not committed).")
    ] = Path("runs/results"),
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Where report.md, tables/, figures/ go.")
    ] = Path("results"),
    executor: ExecutorOpt = "local",
    workers: WorkersOpt = 0,
    ray_address: RayAddressOpt = None,
    suite: Annotated[
        list[str] | None,
        typer.Option(help="Only this suite (repeatable; default: every suite of results/)."),
    ] = None,
    quick: Annotated[
        bool, typer.Option(help="Every suite's reduced budget (minutes), as `bench --quick`.")
    ] = False,
    run: Annotated[
        bool, typer.Option(help="Run what is missing first (--no-run: publish what is done).")
    ] = True,
    method: Annotated[
        list[str] | None,
        typer.Option(
            help="Only this method's runs (repeatable; with the default objective's, for the "
            "paired differences), then replace just its rows of results/; the rest stays."
        ),
    ] = None,
    whole_suites: Annotated[
        bool,
        typer.Option(
            help="With --suite: run every run of those suites, then replace just their "
            "sections, tables and figures of results/; the other suites stay."
        ),
    ] = False,
    relabel: Annotated[
        bool,
        typer.Option(
            help="Run nothing: re-render results/'s labels, proposer column, lower bound and "
            "method tables from its committed CSVs (figures stay)."
        ),
    ] = False,
) -> None:
    """Every suite at full budget (offline proposer, resumable), then results/.

    It writes results/report.md, tables/*.csv, figures/*.png, results/COMMANDS.md and
    meta.json; the runs stay in the bench directory, which a rerun resumes. With --method, only
    that method's runs are made and only its rows of results/ rewritten (meta.json and
    results/COMMANDS.md record which, at which commit)."""

    if relabel:
        from modevolve.experiments.relabel import relabel_results

        check_output_dir(out, "--out")
        files = relabel_results(out, command=rerun_command(""))
        console.print(escape(f"re-rendered {len(files)} files of {out} from its committed CSVs"))
        return
    suites = tuple(suite) if suite else RESULT_SUITES
    methods = tuple(dict.fromkeys(method or ()))
    check_output_dir(bench, "--bench")
    check_output_dir(out, "--out")
    if methods:
        check_rows(suites, methods, quick)
    if whole_suites and (not suite or methods):
        raise ModevolveError("--whole-suites needs --suite and no --method")
    if run:
        ex = make_executor(executor, workers, ray_address)
        console.print(
            f"[bold]results[/bold]: {len(suites)} suites -> {escape(str(bench))} "
            f"({executor}, {ex.workers} workers)"
        )

        def done(name: str, outcome: SuiteOutcome) -> None:
            console.print(f"[bold]{escape(name)}[/bold]: ", end="")
            print_outcome(outcome)

        try:
            run_all(
                bench,
                ex,
                suites,
                quick=quick,
                on_suite=done,
                methods=selected(methods) if methods else (),
            )
        except KeyboardInterrupt:
            raise KeyboardInterrupt(
                f"interrupted; finished runs are kept in {bench / 'runs'}; continue with: "
                f"{rerun_command('')} (finished runs are skipped)"
            ) from None
        finally:
            ex.close()
    if whole_suites:
        files = republish_suites(bench, out, suites, quick=quick, command=rerun_command(""))
        console.print(escape(f"replaced {', '.join(suites)} in {len(files)} files of {out}"))
        return
    if methods:
        command = rerun_command("")
        files = republish_rows(bench, out, suites, methods, quick=quick, command=command)
        console.print(escape(f"rewrote the rows of {', '.join(methods)} in {len(files)} files"))
        return
    path = publish(bench, out, suites, quick)
    total = sum(t.wall_s for t in suite_times(bench, suites, quick))
    took = f"{total:.1f} s" if total < 120 else f"{total / 60:.1f} min"
    console.print(escape(f"wrote {path} ({took} of wall time in {bench}, all sessions)"))
