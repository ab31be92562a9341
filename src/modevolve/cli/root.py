"""The root `modevolve` app: its groups and commands, and `main`, the console entry point.

Start-up is kept short: the modules imported here import typer and rich only, and every command
imports the parts of the package it uses when it runs. Every command runs inside the one error
handler (`common.handle_errors`): an error the user can fix is one line on stderr (exit 2), Ctrl-C
exits 130, and only a bug shows a traceback (exit 70).
"""

from __future__ import annotations

import gc
import importlib
import logging
import shutil
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from typer.core import TyperCommand

from modevolve.cli.bench import bench_cmd
from modevolve.cli.common import GuardedGroup, check_output_dir, resolve_city_scenario
from modevolve.cli.data import data_app
from modevolve.cli.evolve import evolve_cmd, report_cmd
from modevolve.cli.llm import llm_app
from modevolve.cli.objective import objective_app
from modevolve.cli.options import CityOpt, HorizonOpt, RunDirOpt, ScenarioOpt, SeedOpt
from modevolve.cli.results import results_cmd
from modevolve.cli.simulate import simulate_cmd
from modevolve.registry import REGISTRY

#: Sub-apps imported only when they run (their modules import much of the package):
#: name -> (module, attribute, one-line help for `modevolve --help`).
LAZY_APPS: dict[str, tuple[str, str, str]] = {
    "prompt": (
        "modevolve.cli.prompt",
        "prompt_app",
        "The prompts of the LLM-optimizer protocol (P_sys, P_geo, P_model, ..., W1/W2/W3).",
    ),
}


class LazyGroup(GuardedGroup):
    """The root group: guarded, and its `LAZY_APPS` are imported on first use, not to list them."""

    _listing = False

    def list_commands(self, ctx: Any) -> list[str]:
        return [*super().list_commands(ctx), *(n for n in LAZY_APPS if n not in self.commands)]

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        if cmd_name in self.commands or cmd_name not in LAZY_APPS:
            return super().get_command(ctx, cmd_name)
        module, attr, help_text = LAZY_APPS[cmd_name]
        if self._listing:
            return TyperCommand(cmd_name, help=help_text, short_help=help_text)
        cmd = typer.main.get_group(getattr(importlib.import_module(module), attr))
        cmd.name = cmd_name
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
city_app = typer.Typer(help="The shipped cities and city folders.", no_args_is_help=True)
scenario_app = typer.Typer(
    help="Scenarios: the paper's suite, generated, or a folder.", no_args_is_help=True
)
app.add_typer(city_app, name="city")
app.add_typer(scenario_app, name="scenario")
app.add_typer(data_app, name="data")
app.add_typer(llm_app, name="llm")
app.add_typer(objective_app, name="objective")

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


@city_app.command("list")
def city_list() -> None:
    """List the shipped cities."""
    from modevolve.cities import BUILTIN_CITIES  # keeps start-up light

    for key, (_, desc) in BUILTIN_CITIES.items():
        console.print(f"[bold]{key}[/bold]  {escape(desc)}")


@city_app.command("show")
def city_show(name: Annotated[str, typer.Argument(help="nyc, chicago, or a city folder.")]) -> None:
    """Print a city's zones and travel-time / OD-frequency statistics."""
    from modevolve.cities import load_city  # keeps start-up light

    city = load_city(name)
    table = Table(title=escape(f"{city.name}: {city.description}"))
    for col in ("zone_id", "name", "mean TT out (s)", "mean TT in (s)", "OD share out"):
        table.add_column(col)
    n = city.n_zones
    for i, (z, label) in enumerate(zip(city.zone_ids, city.zone_names, strict=True)):
        out = city.travel_time[i].sum() / (n - 1)
        inn = city.travel_time[:, i].sum() / (n - 1)
        table.add_row(
            str(z), escape(label), f"{out:.0f}", f"{inn:.0f}", f"{city.od_frequency[i].sum():.3f}"
        )
    console.print(table)
    for key, value in city.stats().items():
        text = f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}"
        console.print(escape(text))


@scenario_app.command("list")
def scenario_list() -> None:
    """List the paper's nine scenarios (S2 is the released instance of each city)."""
    from modevolve.scenarios import SUITE, SUITE_SEED_BASE  # keeps start-up light

    table = Table(title="The paper's scenarios (Tables 1 and 2)")
    for col in ("key", "P", "C", "T (s)", "source"):
        table.add_column(col)
    for key, (p, c, t) in SUITE.items():
        src = (
            "released instance"
            if key == "S2"
            else f"generated, seed {SUITE_SEED_BASE + int(key[1:])}"
        )
        table.add_row(key, str(p), str(c), str(t), src)
    console.print(table)
    console.print(
        "A name P{passengers}_C{taxis}_T{seconds} (e.g. P65_C80_T600: 65 passengers, 80 taxis, "
        "requests within 600 s) is generated with --seed."
    )


@scenario_app.command("make")
def scenario_make(
    out: Annotated[Path, typer.Argument(help="Instance directory to write.")],
    city: CityOpt = None,
    scenario: ScenarioOpt = "S1",
    seed: SeedOpt = 0,
) -> None:
    """Write a scenario as an instance directory (passengers.csv, taxis.csv, scenario.json)."""
    from modevolve.scenarios import save_instance  # keeps start-up light

    check_output_dir(out, "instance folder")
    sc = resolve_city_scenario(city, scenario, seed=seed)
    save_instance(sc, out)
    console.print(
        escape(
            f"wrote {sc.label} ({len(sc.requests)} passengers, {len(sc.vehicles)} taxis) to {out}"
        )
    )


@scenario_app.command("show")
def scenario_show(
    path: Annotated[
        str | None, typer.Argument(help="An instance folder or a scenario name (or --scenario).")
    ] = None,
    city: CityOpt = None,
    scenario: ScenarioOpt = "S2",
    seed: SeedOpt = 0,
    horizon: HorizonOpt = None,
) -> None:
    """Print a scenario's summary."""
    sc = resolve_city_scenario(city, path or scenario, seed=seed, horizon=horizon)
    for key, value in sc.summary().items():
        console.print(escape(f"{key}: {value}"))


app.command("simulate")(simulate_cmd)


DEMO_NEXT = (
    "What this was: the paper's method on NYC scenario S2 = P65_C80_T600 (65 passengers, "
    "80 taxis, requests within 600 s, the authors' released instance). Each individual is a "
    "level-1 objective written step by step (here by the offline proposer, no LLM); its fitness "
    "is the passengers' total wait, so lower is better. The table compares the best evolved "
    "objective with the paper's default and with first-job-wait, the yardstick to beat.\n"
    "Try next:\n"
    "  modevolve simulate --scenario S2 --objective {steps}   (replay the best exactly)\n"
    "  modevolve evolve --scenario S9 --run-dir runs/s9   (a larger scenario, S1..S9)\n"
    "  modevolve llm ping   (then --proposer llm with a model)\n"
    "  modevolve bench table1 --out runs/bench --quick   (the paper's Table 1, reduced)"
)


@app.command("demo")
def demo(
    run_dir: RunDirOpt = Path("runs/demo"),
) -> None:
    """The main job on the built-in defaults: the paper's evolution (population 5, 10 iterations)
    with the offline proposer (no LLM) on NYC S2, then its comparison table."""
    check_output_dir(run_dir, "--run-dir")
    if (run_dir / "config.json").exists():
        shutil.rmtree(run_dir)
    evolve_cmd(proposer="offline", run_dir=run_dir, json_out=run_dir / "summary_cli.json")
    report_cmd(run_dir)
    console.print(escape(DEMO_NEXT.format(steps=run_dir / "best" / "steps")))


app.command("evolve")(evolve_cmd)
app.command("report")(report_cmd)
app.command("bench")(bench_cmd)
app.command("results")(results_cmd)


def main() -> None:
    """Console entry point: run `app`; its guarded root group reports every error."""
    try:
        app()
    finally:
        # The process exits now and every file is written and closed: spare the interpreter's
        # final garbage collections over the ~900 imported modules (about 0.1 s).
        gc.freeze()
