"""The root `modevolve` app and `main`, the console entry point.

Start-up is kept short: this module imports typer, rich and the method registry only. Every other
command lives in its own module (`COMMANDS`), imported when that command runs or shows its own
help, so a command module imports what it needs at its top. Every command runs inside the one
error handler (`errors.handle_errors`): an error the user can fix is one line on stderr (exit 2),
Ctrl-C exits 130, and only a bug shows a traceback (exit 70).
"""

from __future__ import annotations

import gc
import importlib
import logging
from dataclasses import dataclass
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from typer.core import TyperCommand

from modevolve.cli.errors import GuardedGroup, flush_stdout
from modevolve.registry import REGISTRY


@dataclass(frozen=True)
class LazyCommand:
    """A command (a function) or a group (a `typer.Typer`) of `module`, listed by `--help` with
    `help` before its module is imported (a test checks that `help` is the command's own)."""

    module: str
    attr: str
    help: str

    def load(self, name: str) -> Any:
        obj = getattr(importlib.import_module(self.module), self.attr)
        if isinstance(obj, typer.Typer):
            group = typer.main.get_group(obj)
            group.name = name
            return group
        one = typer.Typer()
        one.command(name)(obj)
        cmd = typer.main.get_command(one)
        cmd.name = name
        return cmd


#: The commands after `methods`, in the order `modevolve --help` lists them.
COMMANDS: dict[str, LazyCommand] = {
    "simulate": LazyCommand(
        "modevolve.cli.simulate",
        "simulate_cmd",
        "Simulate one scenario with one method and report the passengers' waiting times.",
    ),
    "demo": LazyCommand(
        "modevolve.cli.evolve",
        "demo",
        "The main job on the built-in defaults: the paper's evolution (population 5, 10 "
        "iterations) with the offline proposer (no LLM) on NYC S2, then its comparison table.",
    ),
    "evolve": LazyCommand(
        "modevolve.cli.evolve",
        "evolve_cmd",
        "Evolve level-1 objectives with harmony search over prompts (the paper's method).",
    ),
    "report": LazyCommand(
        "modevolve.cli.evolve",
        "report_cmd",
        "Write report.md and figures for a run directory (an evolution or a bench directory).",
    ),
    "bench": LazyCommand(
        "modevolve.cli.bench",
        "bench_cmd",
        "Run an experiment suite (the paper's tables, ablations, studies); skip what is done.",
    ),
    "results": LazyCommand(
        "modevolve.cli.results",
        "results_cmd",
        "Every suite at full budget (offline proposer, resumable), then results/.",
    ),
    "city": LazyCommand("modevolve.cli.cities", "city_app", "The shipped cities and city folders."),
    "scenario": LazyCommand(
        "modevolve.cli.cities",
        "scenario_app",
        "Scenarios: the paper's suite, generated, or a folder.",
    ),
    "data": LazyCommand(
        "modevolve.cli.data",
        "data_app",
        "Build a city from real trip records (NYC TLC, Chicago, any CSV/parquet) and compare "
        "cities.",
    ),
    "cache": LazyCommand(
        "modevolve.cli.cache",
        "cache_app",
        "The trained-baseline cache ($MODEVOLVE_CACHE): show it, clear it.",
    ),
    "llm": LazyCommand(
        "modevolve.cli.llm", "llm_app", "The LLM endpoint: check it, inspect the reply cache."
    ),
    "objective": LazyCommand(
        "modevolve.cli.objective",
        "objective_app",
        "LLM objective answers: extract, check and compile them (never executed).",
    ),
    "prompt": LazyCommand(
        "modevolve.cli.prompt",
        "prompt_app",
        "The prompts of the LLM-optimizer protocol (P_sys, P_geo, P_model, ..., W1/W2/W3).",
    ),
}


class LazyGroup(GuardedGroup):
    """The root group: guarded; its `COMMANDS` are imported on first use, not to list them."""

    _listing = False

    def list_commands(self, ctx: Any) -> list[str]:
        return [*super().list_commands(ctx), *(n for n in COMMANDS if n not in self.commands)]

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name in self.commands or cmd_name not in COMMANDS:
            return super().get_command(ctx, cmd_name)
        lazy = COMMANDS[cmd_name]
        if self._listing:
            return TyperCommand(cmd_name, help=lazy.help, short_help=lazy.help)
        cmd = lazy.load(cmd_name)
        self.commands[cmd_name] = cmd
        return cmd

    def format_help(self, ctx: Any, formatter: Any) -> None:
        self._listing = True
        try:
            super().format_help(ctx, formatter)
        finally:
            self._listing = False


app = typer.Typer(
    cls=LazyGroup,
    help="LLM-designed objectives for two-level ride-hailing dispatch (NeurIPS 2025 method).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
console = Console()

#: Loggers whose warnings (one per failed LLM call or retry) only `--verbose` prints.
QUIET_LOGGERS = ("modevolve.proposers.llm", "modevolve.llm.client")


@app.callback()
def _main(
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Debug logging.")] = False,
) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not verbose:  # each failed LLM call and retry is recorded and counted; -v shows them
        for name in QUIET_LOGGERS:
            logging.getLogger(name).setLevel(logging.ERROR)


@app.command("methods")
def methods_cmd() -> None:
    """Every method a suite or `simulate` can name: label, table category, kind, extra needed."""
    table = Table(title="modevolve methods")
    cols = ("name", "label", "category", "kind", "variant_of", "needs", "description")
    for col in cols:
        table.add_column(col, overflow="fold")
    for m in REGISTRY.values():
        row = m.row()
        table.add_row(*(escape(row[c]) for c in cols))
    console.print(table)


def main() -> None:
    """Console entry point: run `app`; its guarded root group reports every error."""
    try:
        app()
    finally:
        flush_stdout()
        # The process exits now and every file is written and closed: spare the interpreter's
        # final garbage collections over the ~900 imported modules (about 0.1 s).
        gc.freeze()
