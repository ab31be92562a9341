"""The `modevolve` command line: argument parsing and printing only; the work is in the library."""

from __future__ import annotations

import functools
import json
import logging
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from modevolve.cities import BUILTIN_CITIES, load_city
from modevolve.cli_bench import bench_cmd
from modevolve.cli_data import data_app
from modevolve.cli_evolve import evolve_cmd, report_cmd
from modevolve.cli_llm import llm_app
from modevolve.cli_objective import objective_app
from modevolve.cli_prompt import prompt_app
from modevolve.dispatch.objectives import MANUAL_OBJECTIVES
from modevolve.errors import ModevolveError
from modevolve.methods import METHODS, run_method
from modevolve.scenarios import SUITE, SUITE_SEED_BASE, resolve_scenario, save_instance
from modevolve.sim import check_invariants

app = typer.Typer(
    help="LLM-designed objectives for two-level ride-hailing dispatch (NeurIPS 2025 method).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
city_app = typer.Typer(help="The shipped cities and city folders.", no_args_is_help=True)
scenario_app = typer.Typer(help="Scenarios: the paper's suite, generated, or a folder.")
app.add_typer(city_app, name="city")
app.add_typer(scenario_app, name="scenario")
app.add_typer(data_app, name="data")
app.add_typer(llm_app, name="llm")
app.add_typer(objective_app, name="objective")
app.add_typer(prompt_app, name="prompt")

console = Console()
err = Console(stderr=True)
F = TypeVar("F", bound=Callable[..., Any])

CityOpt = Annotated[str, typer.Option("--city", "-c", help="nyc, chicago, or a city folder.")]
ScenarioOpt = Annotated[
    str,
    typer.Option("--scenario", "-s", help="S1..S9, a name like P65_C80_T600, or an instance dir."),
]
SeedOpt = Annotated[int, typer.Option(help="Seed for a generated scenario (P.._C.._T.. names).")]
HorizonOpt = Annotated[
    int | None, typer.Option(help="Horizon T in seconds (instance dirs without scenario.json).")
]


def friendly(fn: F) -> F:
    """Print a `ModevolveError` as one line on stderr and exit with status 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except ModevolveError as e:
            err.print(f"[red]error:[/red] {e}", highlight=False, soft_wrap=True)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


@app.callback()
def _main(
    verbose: Annotated[bool, typer.Option("--verbose", "-v", help="Debug logging.")] = False,
) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )


@city_app.command("list")
def city_list() -> None:
    """List the shipped cities."""
    for key, (_, desc) in BUILTIN_CITIES.items():
        console.print(f"[bold]{key}[/bold]  {desc}")


@city_app.command("show")
@friendly
def city_show(name: Annotated[str, typer.Argument(help="nyc, chicago, or a city folder.")]) -> None:
    """Print a city's zones and travel-time / OD-frequency statistics."""
    city = load_city(name)
    table = Table(title=f"{city.name}: {city.description}")
    for col in ("zone_id", "name", "mean TT out (s)", "mean TT in (s)", "OD share out"):
        table.add_column(col)
    n = city.n_zones
    for i, (z, label) in enumerate(zip(city.zone_ids, city.zone_names, strict=True)):
        out = city.travel_time[i].sum() / (n - 1)
        inn = city.travel_time[:, i].sum() / (n - 1)
        table.add_row(
            str(z), label, f"{out:.0f}", f"{inn:.0f}", f"{city.od_frequency[i].sum():.3f}"
        )
    console.print(table)
    for key, value in city.stats().items():
        console.print(f"{key}: {value:.4g}" if isinstance(value, float) else f"{key}: {value}")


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


@scenario_app.command("make")
@friendly
def scenario_make(
    out: Annotated[Path, typer.Argument(help="Instance directory to write.")],
    city: CityOpt = "nyc",
    scenario: ScenarioOpt = "S1",
    seed: SeedOpt = 0,
) -> None:
    """Write a scenario as an instance directory (passengers.csv, taxis.csv, scenario.json)."""
    sc = resolve_scenario(city, scenario, seed=seed)
    save_instance(sc, out)
    console.print(
        f"wrote {sc.label} ({len(sc.requests)} passengers, {len(sc.vehicles)} taxis) to {out}"
    )


@scenario_app.command("show")
@friendly
def scenario_show(
    city: CityOpt = "nyc",
    scenario: ScenarioOpt = "S2",
    seed: SeedOpt = 0,
    horizon: HorizonOpt = None,
) -> None:
    """Print a scenario's summary."""
    sc = resolve_scenario(city, scenario, seed=seed, horizon=horizon)
    for key, value in sc.summary().items():
        console.print(f"{key}: {value}")


@app.command("simulate")
@friendly
def simulate_cmd(
    city: CityOpt = "nyc",
    scenario: ScenarioOpt = "S2",
    seed: SeedOpt = 0,
    horizon: HorizonOpt = None,
    method: Annotated[str, typer.Option(help=f"One of: {', '.join(METHODS)}.")] = "two-level",
    objective: Annotated[
        str,
        typer.Option(
            help=f"Level-1 objective: {', '.join(MANUAL_OBJECTIVES)}, or a file of objective code."
        ),
    ] = "default",
    semantics: Annotated[str, typer.Option(help="paper or online.")] = "paper",
    interval: Annotated[
        int | None, typer.Option(help="Decision interval in s (default 300 paper, 30 online).")
    ] = None,
    tie_seed: Annotated[
        int | None, typer.Option(help="Perturb level-1 costs below their resolution (ties).")
    ] = None,
    ties: Annotated[
        int, typer.Option(help="Repeat over K tie seeds and report mean, sd, min, max.")
    ] = 0,
    backend: Annotated[str, typer.Option(help="MILP backend: highs or gurobi.")] = "highs",
    level1: Annotated[
        str, typer.Option(help="auto (exact assignment algorithm when it applies) or milp.")
    ] = "auto",
    model: Annotated[
        str | None, typer.Option(help="A saved Full RL table / RL-Seq policy (else trained).")
    ] = None,
    proposer: Annotated[
        str, typer.Option(help="funsearch/eoh: offline (no LLM), llm, or auto (llm if configured).")
    ] = "auto",
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the JSON summary.")] = None,
    records: Annotated[
        Path | None, typer.Option(help="Write per-passenger records as CSV.")
    ] = None,
    check: Annotated[bool, typer.Option(help="Verify the run's invariants.")] = True,
) -> None:
    """Simulate one scenario with one method and report the passengers' waiting times."""
    sc = resolve_scenario(city, scenario, seed=seed, horizon=horizon)

    def one(tseed: int | None) -> Any:
        opts: dict[str, Any] = (
            {"objective": objective, "tie_seed": tseed, "backend": backend, "level1": level1}
            if method == "two-level"
            else {}
        )
        if method in ("funsearch", "eoh"):
            opts["proposer"] = proposer
        result = run_method(
            sc, method, semantics=semantics, interval=interval, seed=seed, model=model, **opts
        )
        if check:
            problems = check_invariants(result)
            if problems:
                raise ModevolveError(f"invariant violated: {problems[0]} (+{len(problems) - 1})")
        return result

    result = one(tie_seed)
    print_result(result.metrics)
    summary = dict(result.metrics)
    if ties > 0:
        waits = [one(k).mean_wait_min for k in range(ties)]
        spread = tie_spread(waits)
        summary["ties"] = spread
        console.print(
            f"over {ties} tie seeds: mean {spread['mean']:.2f} min, sd {spread['sd']:.2f}, "
            f"min {spread['min']:.2f}, max {spread['max']:.2f}"
        )
    if json_out:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(summary, indent=2, default=str) + "\n", encoding="utf-8")
        console.print(f"summary written to {json_out}")
    if records:
        result.write_records_csv(records)


def tie_spread(waits: list[float]) -> dict[str, Any]:
    """Mean, sample sd, min and max of mean waits over tie seeds."""
    arr = np.asarray(waits, dtype=float)
    sd = float(arr.std(ddof=1)) if len(arr) > 1 else 0.0
    return {
        "k": len(arr),
        "mean": float(arr.mean()),
        "sd": sd,
        "min": float(arr.min()),
        "max": float(arr.max()),
        "values": [float(w) for w in arr],
    }


def print_result(m: dict[str, Any], title: str | None = None) -> None:
    """A one-run result table."""
    table = Table(title=title or f"{m['city']} {m['scenario']} - {m['method']} ({m['semantics']})")
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = [
        ("mean wait (min)", f"{m['mean_wait_min']:.2f}"),
        ("median wait (s)", f"{m['median_wait_s']:.0f}"),
        ("p90 wait (s)", f"{m['p90_wait_s']:.0f}"),
        ("max wait (s)", f"{m['max_wait_s']:.0f}"),
        ("served / requests", f"{m['n_served']} / {m['n_requests']}"),
        ("completion (s)", str(m["completion_time_s"])),
        ("decisions", str(m["n_decisions"])),
        ("level-1 fallbacks", str(m.get("fallbacks", 0))),
        ("wall (s)", f"{m['wall_s']:.3f}"),
    ]
    for k, v in rows:
        table.add_row(k, v)
    console.print(table)


@app.command("demo")
@friendly
def demo(
    run_dir: Annotated[Path, typer.Option(help="Run directory.")] = Path("runs/demo"),
) -> None:
    """The main job on the built-in defaults: the paper's evolution (population 5, 10 iterations)
    with the offline proposer (no LLM) on NYC S2, then its comparison table."""
    if (run_dir / "config.json").exists():
        shutil.rmtree(run_dir)
    evolve_cmd(proposer="offline", run_dir=run_dir, json_out=run_dir / "summary_cli.json")
    report_cmd(run_dir)


app.command("evolve")(friendly(evolve_cmd))
app.command("report")(friendly(report_cmd))
app.command("bench")(friendly(bench_cmd))


def main() -> None:
    """Console entry point: any `ModevolveError` (also from sub-commands) is one line, exit 2."""
    try:
        app()
    except ModevolveError as e:
        err.print(f"[red]error:[/red] {e}", highlight=False, soft_wrap=True)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
