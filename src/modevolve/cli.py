"""The `modevolve` command line: argument parsing and printing only; the work is in the library.

Start-up is kept short: this module imports typer and rich only, and every command imports the
parts of the package it uses when it runs. `main` is the console entry point: an error the user
can fix is one line on stderr (exit 2), Ctrl-C exits 130, and only a bug shows a traceback.
"""

from __future__ import annotations

import gc
import importlib
import logging
import shutil
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from typer.core import TyperCommand, TyperGroup

from modevolve.cli_bench import bench_cmd
from modevolve.cli_common import (
    BUG_REPORT,
    EXIT_BUG,
    EXIT_ERROR,
    EXIT_INTERRUPTED,
    check_output_file,
    friendly,
    os_error_message,
    preflight_llm,
    print_error,
    resolve_city_scenario,
    write_json_file,
)
from modevolve.cli_data import data_app
from modevolve.cli_evolve import evolve_cmd, report_cmd
from modevolve.cli_llm import llm_app
from modevolve.cli_objective import objective_app
from modevolve.errors import ModevolveError
from modevolve.methods import MANUAL_OBJECTIVE_NAMES, METHODS

#: Sub-apps imported only when they run (their modules import much of the package):
#: name -> (module, attribute, one-line help for `modevolve --help`).
LAZY_APPS: dict[str, tuple[str, str, str]] = {
    "prompt": (
        "modevolve.cli_prompt",
        "prompt_app",
        "The prompts of the LLM-optimizer protocol (P_sys, P_geo, P_model, ..., W1/W2/W3).",
    ),
}


class LazyGroup(TyperGroup):
    """A typer group whose `LAZY_APPS` are imported on first use, not to list them in help."""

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

CityOpt = Annotated[
    str | None,
    typer.Option(
        "--city",
        "-c",
        help="nyc, chicago, or a city folder (default nyc; an instance folder's own city).",
    ),
]
ScenarioOpt = Annotated[
    str,
    typer.Option("--scenario", "-s", help="S1..S9, a name like P65_C80_T600, or an instance dir."),
]
SeedOpt = Annotated[int, typer.Option(help="Seed for a generated scenario (P.._C.._T.. names).")]
HorizonOpt = Annotated[
    int | None, typer.Option(help="Horizon T in seconds (instance dirs without scenario.json).")
]

#: Loggers whose warnings (one per failed LLM call or retry) only `--verbose` prints.
QUIET_LOGGERS = ("modevolve.proposers.llm", "modevolve.llm.client")

__all__ = ["app", "friendly", "main"]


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


@city_app.command("list")
def city_list() -> None:
    """List the shipped cities."""
    from modevolve.cities import BUILTIN_CITIES

    for key, (_, desc) in BUILTIN_CITIES.items():
        console.print(f"[bold]{key}[/bold]  {escape(desc)}")


@city_app.command("show")
@friendly
def city_show(name: Annotated[str, typer.Argument(help="nyc, chicago, or a city folder.")]) -> None:
    """Print a city's zones and travel-time / OD-frequency statistics."""
    from modevolve.cities import load_city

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
    from modevolve.scenarios import SUITE, SUITE_SEED_BASE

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
@friendly
def scenario_make(
    out: Annotated[Path, typer.Argument(help="Instance directory to write.")],
    city: CityOpt = None,
    scenario: ScenarioOpt = "S1",
    seed: SeedOpt = 0,
) -> None:
    """Write a scenario as an instance directory (passengers.csv, taxis.csv, scenario.json)."""
    from modevolve.cli_common import check_output_dir
    from modevolve.scenarios import save_instance

    check_output_dir(out, "instance folder")
    sc = resolve_city_scenario(city, scenario, seed=seed)
    save_instance(sc, out)
    console.print(
        escape(
            f"wrote {sc.label} ({len(sc.requests)} passengers, {len(sc.vehicles)} taxis) to {out}"
        )
    )


@scenario_app.command("show")
@friendly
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


@app.command("simulate")
@friendly
def simulate_cmd(
    city: CityOpt = None,
    scenario: ScenarioOpt = "S2",
    seed: SeedOpt = 0,
    horizon: HorizonOpt = None,
    method: Annotated[str, typer.Option(help=f"One of: {', '.join(METHODS)}.")] = "two-level",
    objective: Annotated[
        str,
        typer.Option(
            help=f"Level-1 objective: {', '.join(MANUAL_OBJECTIVE_NAMES)}, or a file of "
            "objective code."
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
        str,
        typer.Option(
            help="Level-1 route: auto (by the objective's structure), milp (always the MILP) "
            "or assignment (the exact assignment route; an error where it cannot apply)."
        ),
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
    check_output_file(json_out, "--json")
    check_output_file(records, "--records")
    if method not in METHODS:
        raise ModevolveError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    if ties < 0:
        raise ModevolveError(f"--ties must be >= 0, got {ties}")
    if ties and method != "two-level":
        raise ModevolveError("--ties applies to --method two-level only")
    if semantics not in ("paper", "online"):
        raise ModevolveError(f"--semantics must be paper or online, got {semantics!r}")
    if method == "two-level":
        from modevolve.solvers import require_backend

        require_backend(backend)
        _precheck_objective_file(objective)
    elif backend != "highs" or objective != "default":
        used = "--backend" if backend != "highs" else "--objective"
        raise ModevolveError(f"{used} applies to --method two-level only, not {method!r}")
    if method in ("funsearch", "eoh") and proposer != "offline":
        from modevolve.llm import load_settings

        llm = load_settings()
        if llm.configured():
            preflight_llm(llm)
    sc = resolve_city_scenario(city, scenario, seed=seed, horizon=horizon)
    two_level = {"objective": objective, "backend": backend, "level1": level1}
    run = (sc, method, semantics, interval, seed, model, proposer)
    result, extra = _simulate_once(*run, tie_seed, two_level, check)
    summary = dict(result.metrics)
    summary.update(extra)
    print_result(summary)
    if ties > 0:
        waits = [_simulate_once(*run, k, two_level, check)[0].mean_wait_min for k in range(ties)]
        spread = tie_spread(waits)
        summary["ties"] = spread
        console.print(
            f"over {ties} tie seeds: mean {spread['mean']:.2f} min, sd {spread['sd']:.2f}, "
            f"min {spread['min']:.2f}, max {spread['max']:.2f}"
        )
    if json_out:
        write_json_file(json_out, summary)
        console.print(escape(f"summary written to {json_out}"))
    if records:
        result.write_records_csv(records)
        console.print(escape(f"records written to {records}"))


def _precheck_objective_file(spec: str) -> None:
    """An empty or code-less `--objective FILE` is said in words for the person, not the LLM."""
    path = Path(spec)
    if spec in MANUAL_OBJECTIVE_NAMES or spec == "-" or not path.is_file():
        return
    text = path.read_text(encoding="utf-8", errors="replace")
    kinds = f"a manual objective ({', '.join(MANUAL_OBJECTIVE_NAMES)}) or a file of objective code"
    if not text.strip():
        raise ModevolveError(f"--objective {spec}: the file is empty; give {kinds}")
    from modevolve.objective_code import ObjectiveCodeError, parse_answer

    try:
        parse_answer(text)
    except ObjectiveCodeError as e:
        if e.verdict.error_kind == "extraction":
            raise ModevolveError(
                f"--objective {spec}: no objective code in the file; it must hold "
                "`def dynamic_obj_func(self): ...` or the paper's JSON answer with an obj_code key"
            ) from None


def _simulate_once(
    sc: Any,
    method: str,
    semantics: str,
    interval: int | None,
    seed: int,
    model: str | None,
    proposer: str,
    tie_seed: int | None,
    two_level: dict[str, Any],
    check: bool,
) -> tuple[Any, dict[str, Any]]:
    """One run of `method`; FunSearch/EoH search first and say so (their wall_s includes it)."""
    from modevolve.methods import make_planner, run_method
    from modevolve.sim import check_invariants, simulate

    extra: dict[str, Any] = {}
    if method in ("funsearch", "eoh"):
        t0 = time.perf_counter()
        planner = make_planner(
            method, scenario=sc, seed=seed, proposer=proposer, semantics=semantics
        )
        search_s = time.perf_counter() - t0
        found = getattr(planner, "search", None)
        if found is not None:
            console.print(
                escape(
                    f"{method}: searched {len(found.samples)} programs with {found.proposer} "
                    f"in {search_s:.1f} s (best {found.best_fitness:.2f} min on this scenario); "
                    "simulating the best"
                )
            )
        result = simulate(sc, planner, semantics=semantics, interval=interval)
        extra = {"search_wall_s": search_s, "wall_s": result.metrics["wall_s"] + search_s}
    else:
        opts = {**two_level, "tie_seed": tie_seed} if method == "two-level" else {}
        result = run_method(
            sc, method, semantics=semantics, interval=interval, seed=seed, model=model, **opts
        )
    if check:
        problems = check_invariants(result)
        if problems:
            raise ModevolveError(f"invariant violated: {problems[0]} (+{len(problems) - 1})")
    return result, extra


def tie_spread(waits: list[float]) -> dict[str, Any]:
    """Mean, sample sd, min and max of mean waits over tie seeds."""
    import statistics

    values = [float(w) for w in waits]
    return {
        "k": len(values),
        "mean": statistics.fmean(values),
        "sd": statistics.stdev(values) if len(values) > 1 else 0.0,
        "min": min(values),
        "max": max(values),
        "values": values,
    }


def print_result(m: dict[str, Any], title: str | None = None) -> None:
    """A one-run result table."""
    default = f"{m['city']} {m['scenario']} - {m['method']} ({m['semantics']})"
    table = Table(title=escape(title or default))
    table.add_column("metric")
    table.add_column("value", justify="right")
    rows = [
        ("mean wait (min, lower is better)", f"{m['mean_wait_min']:.2f}"),
        ("median wait (s)", f"{m['median_wait_s']:.0f}"),
        ("p90 wait (s)", f"{m['p90_wait_s']:.0f}"),
        ("max wait (s)", f"{m['max_wait_s']:.0f}"),
        ("served / requests", f"{m['n_served']} / {m['n_requests']}"),
        ("completion (s)", str(m["completion_time_s"])),
        ("decisions", str(m["n_decisions"])),
        ("level-1 fallbacks", str(m.get("fallbacks", 0))),
        ("wall (s)", f"{m['wall_s']:.3f}"),
    ]
    if "search_wall_s" in m:
        rows.append(("of which search (s)", f"{m['search_wall_s']:.3f}"))
    for k, v in rows:
        table.add_row(k, v)
    console.print(table)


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
@friendly
def demo(
    run_dir: Annotated[Path, typer.Option(help="Run directory.")] = Path("runs/demo"),
) -> None:
    """The main job on the built-in defaults: the paper's evolution (population 5, 10 iterations)
    with the offline proposer (no LLM) on NYC S2, then its comparison table."""
    from modevolve.cli_common import check_output_dir

    check_output_dir(run_dir, "--run-dir")
    if (run_dir / "config.json").exists():
        shutil.rmtree(run_dir)
    evolve_cmd(proposer="offline", run_dir=run_dir, json_out=run_dir / "summary_cli.json")
    report_cmd(run_dir)
    console.print(escape(DEMO_NEXT.format(steps=run_dir / "best" / "steps")))


app.command("evolve")(friendly(evolve_cmd))
app.command("report")(friendly(report_cmd))
app.command("bench")(friendly(bench_cmd))


def main() -> None:
    """Console entry point. A `ModevolveError` or an OS error on a path is one line on stderr
    (exit 2); Ctrl-C exits 130; any other exception is a bug: its traceback and how to report it
    (exit 70)."""
    try:
        _run_app()
    finally:
        # The process exits now and every file is written and closed: spare the interpreter's
        # final garbage collections over the ~900 imported modules (about 0.1 s).
        gc.freeze()


def _run_app() -> None:
    try:
        app()
    except ModevolveError as e:
        print_error(str(e))
        sys.exit(EXIT_ERROR)
    except OSError as e:
        print_error(os_error_message(e))
        sys.exit(EXIT_ERROR)
    except KeyboardInterrupt:
        print_error("interrupted", prefix="stopped")
        sys.exit(EXIT_INTERRUPTED)
    except Exception:  # a bug: show it, and say how to report it
        import traceback

        traceback.print_exc()
        print_error(BUG_REPORT, prefix="internal error")
        sys.exit(EXIT_BUG)


if __name__ == "__main__":
    main()
