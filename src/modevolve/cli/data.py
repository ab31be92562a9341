"""`modevolve data`: build a city folder from trip records, compare two cities.

Thin typer layer over `modevolve.cities.build` and `modevolve.cities.compare`; errors are raised as
`DataError` for the root app's error handler to print as one line.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from modevolve.cities.build import build_city
from modevolve.cities.compare import compare_cities, comparison_tables
from modevolve.cli.options import JsonFlagOpt, finite
from modevolve.errors import DataError

data_app = typer.Typer(
    help="Build a city from real trip records (NYC TLC, Chicago, any CSV/parquet) and compare "
    "cities.",
    no_args_is_help=True,
)


@data_app.command("build")
def build(
    source: Annotated[str, typer.Option(help="nyc-tlc, chicago or generic.")],
    zones: Annotated[
        str,
        typer.Option(
            help="Zone ids ('4,12,13', ranges '1-77'), a shipped city (nyc, chicago) or a zones "
            "CSV (zone_id[,name] or the TLC lookup LocationID,...,Zone)."
        ),
    ],
    out: Annotated[Path, typer.Option(help="City folder to write.")],
    trips: Annotated[
        list[str] | None,
        typer.Option(help="Trip file, folder or quoted glob; repeatable; more files may follow."),
    ] = None,
    files: Annotated[
        list[str] | None, typer.Argument(help="More trip files.", show_default=False)
    ] = None,
    peak: Annotated[
        str | None,
        typer.Option(
            help="Pickup hours START-END, end exclusive (default: nyc-tlc 12-22, chicago 8-19, "
            "generic 0-24)."
        ),
    ] = None,
    weekdays: Annotated[bool, typer.Option(help="Keep Monday-Friday pickups only.")] = False,
    column: Annotated[
        list[str] | None,
        typer.Option(
            help="ROLE=NAME column mapping (roles: pickup, dropoff, seconds, origin, "
            "destination, miles, km); repeatable; overrides the source's defaults."
        ),
    ] = None,
    min_trips: Annotated[
        int, typer.Option(help="Pairs with fewer kept trips get the shortest observed path.")
    ] = 5,
    max_speed_kmh: Annotated[
        float, typer.Option(help="Drop faster trips.", callback=finite)
    ] = 100.0,
    min_seconds: Annotated[float, typer.Option(help="Drop shorter trips.", callback=finite)] = 60.0,
    max_seconds: Annotated[
        float, typer.Option(help="Drop longer trips.", callback=finite)
    ] = 10800.0,
    datetime_format: Annotated[
        str | None, typer.Option(help="strftime format of text time stamps (else auto).")
    ] = None,
    force: Annotated[bool, typer.Option(help="Overwrite a city already in --out.")] = False,
) -> None:
    """Build a city folder (zones, peak travel times, OD frequency, build.json) from trips."""

    report = build_city(
        source,
        [*(trips or []), *(files or [])],
        zones,
        out,
        peak=peak,
        weekdays=weekdays,
        columns=_parse_columns(column or []),
        min_trips=min_trips,
        max_speed_kmh=max_speed_kmh,
        min_seconds=min_seconds,
        max_seconds=max_seconds,
        datetime_format=datetime_format,
        overwrite=force,
    )
    title = f"built {report.out} ({report.source}, {len(report.inputs)} files)"
    table = Table(title=escape(title))
    table.add_column("count")
    table.add_column("value", justify="right")
    table.add_row("rows read", f"{report.rows_read:,}")
    table.add_row("rows kept", f"{report.rows_kept:,}")
    for reason, n in report.dropped.items():
        if n:
            table.add_row(escape(f"dropped: {reason}"), f"{n:,}")
    table.add_row("zone pairs observed", str(report.pairs_observed))
    table.add_row("zone pairs filled (shortest path)", str(report.pairs_filled))
    table.add_row("seconds", f"{report.elapsed_s:.1f}")
    Console().print(table)


@data_app.command("compare")
def compare(
    city: Annotated[str, typer.Argument(help="City folder or shipped city name.")],
    reference: Annotated[str, typer.Argument(help="Reference city (folder or nyc, chicago).")],
    top: Annotated[int, typer.Option(help="Top OD pairs to list for each city.")] = 5,
    as_json: JsonFlagOpt = False,
) -> None:
    """Show how CITY differs from REFERENCE: zones, travel times, OD frequency, top pairs."""

    result = compare_cities(city, reference, top=top)
    console = Console()
    if as_json:
        console.print_json(json.dumps(result))
        return
    for table in comparison_tables(result):
        console.print(table)


def _parse_columns(items: list[str]) -> dict[str, str]:
    mapping: dict[str, str] = {}
    for item in items:
        role, sep, name = item.partition("=")
        if not sep or not role.strip() or not name.strip():
            raise DataError(f"--column {item!r}: expected ROLE=NAME, like pickup=start_time")
        mapping[role.strip().lower()] = name.strip()
    return mapping
