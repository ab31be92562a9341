"""`modevolve city ...` and `modevolve scenario ...`: the shipped cities, the paper's scenarios,
generated scenarios and instance folders."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from modevolve.cities import BUILTIN_CITIES, load_city
from modevolve.cli.common import check_output_dir, resolve_city_scenario
from modevolve.cli.errors import GuardedGroup
from modevolve.cli.options import CityOpt, HorizonOpt, ScenarioOpt, SeedOpt
from modevolve.scenarios import SUITE, SUITE_SEED_BASE, save_instance

console = Console()
city_app = typer.Typer(
    cls=GuardedGroup, help="The shipped cities and city folders.", no_args_is_help=True
)
scenario_app = typer.Typer(
    cls=GuardedGroup,
    help="Scenarios: the paper's suite, generated, or a folder.",
    no_args_is_help=True,
)


@city_app.command("list")
def city_list() -> None:
    """List the shipped cities."""
    for key, (_, desc) in BUILTIN_CITIES.items():
        console.print(f"[bold]{key}[/bold]  {escape(desc)}")


@city_app.command("show")
def city_show(name: Annotated[str, typer.Argument(help="nyc, chicago, or a city folder.")]) -> None:
    """Print a city's zones and travel-time / OD-frequency statistics."""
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
        "requests within 600 s) is generated with --seed; DAY_P{passengers}_C{taxis} (e.g. "
        "DAY_P200000_C4000) is a 24-hour day whose request times follow the city's "
        "time-of-day profile; a trailing _S (DAY_P200000_C4000_S) starts its taxis spread by "
        "the first hour's demand."
    )


@scenario_app.command("make")
def scenario_make(
    out: Annotated[Path, typer.Argument(help="Instance directory to write.")],
    city: CityOpt = None,
    scenario: ScenarioOpt = "S1",
    seed: SeedOpt = 0,
) -> None:
    """Write a scenario as an instance directory (passengers.csv, taxis.csv, scenario.json)."""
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
