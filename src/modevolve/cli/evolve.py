"""`modevolve evolve` and `modevolve report`: the full method from the command line."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.live import Live
from rich.markup import escape
from rich.table import Table

from modevolve.cities import load_city
from modevolve.cli.bench import make_executor
from modevolve.cli.common import (
    check_output_dir,
    check_output_file,
    interruptible,
    preflight_llm,
    rerun_command,
    resolve_city_scenario,
    write_json_file,
)
from modevolve.cli.errors import fail
from modevolve.cli.options import (
    BaseUrlOpt,
    BudgetOpt,
    CityOpt,
    ConfigOpt,
    ExecutorOpt,
    HorizonOpt,
    JsonFileOpt,
    LLMModelOpt,
    MaybeCompositionOpt,
    MaybeHmcrOpt,
    MaybeIterationsOpt,
    MaybeLoopOpt,
    MaybeParOpt,
    MaybePopulationOpt,
    MaybeSeedOpt,
    MaybeSemanticsOpt,
    MaybeTemperatureOpt,
    MaybeWorkersOpt,
    ProposerOpt,
    RayAddressOpt,
    RunDirOpt,
    ScenarioOpt,
    ScenarioSeedOpt,
    TestSeedsOpt,
    TrainSeedsOpt,
    ValidateSeedsOpt,
)
from modevolve.errors import ModevolveError
from modevolve.evolve import (
    EvolveResult,
    EvolveSettings,
    Executor,
    evolve,
    load_evolve_settings,
)
from modevolve.evolve.heldout import HeldOut, generation_sizes
from modevolve.evolve.rundir import RunDir
from modevolve.experiments.report import report_any
from modevolve.instance_sets import InstanceSets
from modevolve.llm import LLMClient, LLMEndpointDown, LLMSettings
from modevolve.llm.settings import env_name
from modevolve.proposers import ObjectiveProposer
from modevolve.proposers.factory import make_proposer
from modevolve.scenarios import Scenario, check_seed

console = Console()


def _status_text(state: dict[str, Any]) -> str:
    return (
        f"generation {state['gen']}/{state['iterations']}  "
        f"individuals {state['done']}/{state['total']}  best {state['best']}  "
        f"queries {state['queries']} (errors {state['errors']})  tokens {state['tokens']}"
    )


def _status(state: dict[str, Any]) -> Table:
    t = Table.grid(padding=(0, 2))
    t.add_row(
        f"generation {state['gen']}/{state['iterations']}",
        f"individuals {state['done']}/{state['total']}",
        f"best {state['best']}",
        f"queries {state['queries']} (errors {state['errors']})",
        f"tokens {state['tokens']}",
    )
    return t


def llm_client(prop: ObjectiveProposer) -> LLMClient | None:
    """The `LLMClient` an LLM proposer calls, else None."""

    client = getattr(prop, "client", None)
    return client if isinstance(client, LLMClient) else None


def preflight_proposer(prop: ObjectiveProposer) -> None:
    """Before the first generation: an LLM proposer's endpoint must answer (as `llm ping`)."""

    client = llm_client(prop)
    if client is not None:
        preflight_llm(client.settings)


def sent_temperature(
    settings: EvolveSettings, llm: LLMSettings | None, table: float | None, config: Path | None
) -> EvolveSettings:
    """`settings` with the temperature the LLM is sent, so that the run records what it sends.

    One precedence for the temperature: `--temperature` > MODEVOLVE_LLM_TEMPERATURE > the
    config file (`[llm] temperature` or `[evolve] temperature`, `table`; both, different, is an
    error) > 0.9. The LLM settings hold the result: `make_proposer` had `table` as their default.
    """

    if llm is None:
        return settings
    env_set = bool(os.environ.get(env_name("temperature"), "").strip())
    if table is not None and not env_set and llm.temperature != table:
        raise ModevolveError(
            f"{config}: temperature is {table:g} in [evolve] but {llm.temperature:g} in [llm]; "
            "set it in one table"
        )
    return settings.model_copy(update={"temperature": llm.temperature})


def _count_individuals(run_dir: Path) -> int:
    return len(RunDir(run_dir).individual_files())


def evolve_cmd(
    city: CityOpt = None,
    scenario: ScenarioOpt = "S2",
    horizon: HorizonOpt = None,
    seed: MaybeSeedOpt = None,
    scenario_seed: ScenarioSeedOpt = None,
    train_seeds: TrainSeedsOpt = None,
    validate_seeds: ValidateSeedsOpt = None,
    test_seeds: TestSeedsOpt = None,
    budget: BudgetOpt = None,
    proposer: ProposerOpt = "auto",
    replay: Annotated[
        Path | None, typer.Option(help="Recorded answers for --proposer replay.")
    ] = None,
    preset: Annotated[
        str | None,
        typer.Option(
            help="paper (the paper's method, default) or best (level 1 in rounds, chain-aware "
            "components, population 10 x 40 iterations unless given)."
        ),
    ] = None,
    population: MaybePopulationOpt = None,
    iterations: MaybeIterationsOpt = None,
    hmcr: MaybeHmcrOpt = None,
    par: MaybeParOpt = None,
    loop: MaybeLoopOpt = None,
    composition: MaybeCompositionOpt = None,
    temperature: MaybeTemperatureOpt = None,
    semantics: MaybeSemanticsOpt = None,
    workers: MaybeWorkersOpt = None,
    executor: ExecutorOpt = "local",
    ray_address: RayAddressOpt = None,
    config: ConfigOpt = None,
    base_url: BaseUrlOpt = None,
    model: LLMModelOpt = None,
    replay_only: Annotated[
        bool | None,
        typer.Option(
            "--replay-only/--no-replay-only",
            help="Never call the endpoint; answers must be in the cache.",
        ),
    ] = None,
    run_dir: RunDirOpt = Path("runs/evolve"),
    resume: Annotated[bool, typer.Option(help="Continue the run in --run-dir.")] = False,
    json_out: JsonFileOpt = None,
    reposition: Annotated[
        str,
        typer.Option(
            help="none (default) or evolved: evolve a repositioning objective for idle taxis "
            "beside the assignment objectives (docs/repositioning.md)."
        ),
    ] = "none",
) -> None:
    """Evolve level-1 objectives with harmony search over prompts (the paper's method).

    Every setting is taken from its flag when given, else the environment (MODEVOLVE_LLM_*),
    else the --config file (`[evolve]`, `[llm]`), else its default.

    Held-out evaluation (docs/policies.md): with --train-seeds the fitness is the mean over those
    instances of --scenario's shape, --validate-seeds picks the returned policy among the best
    candidates and --test-seeds scores it; --budget caps the simulations of one training
    instance the search spends.
    """

    check_output_dir(run_dir, "--run-dir")
    check_output_file(json_out, "--json")
    if reposition not in ("none", "evolved"):
        raise ModevolveError(f"--reposition must be none or evolved, got {reposition!r}")
    sets = InstanceSets.from_options(train_seeds, validate_seeds, test_seeds)
    if sets.active and scenario_seed is not None:
        raise ModevolveError(
            "--scenario-seed picks one instance; --train-seeds already names the instances "
            "searched on: give one of them"
        )
    if budget is not None and iterations is not None:
        raise ModevolveError(
            "--budget sets the generations (docs/policies.md); drop --iterations or --budget"
        )
    settings = load_evolve_settings(
        config,
        preset=preset,
        population=population,
        iterations=iterations,
        hmcr=hmcr,
        par=par,
        loop=loop,
        composition=composition,
        temperature=temperature,
        semantics=semantics,
        seed=seed,
        workers=workers,
    )
    if ray_address is not None and executor != "ray":
        raise ModevolveError("--ray-address needs --executor ray")
    held_out = None
    if sets.active:
        check_seed(settings.seed, "--seed")
        held_out = HeldOut.build(load_city(city or "nyc"), scenario, sets, horizon)
        sc = held_out.train[0]
    else:
        sc = resolve_city_scenario(
            city, scenario, seed=settings.seed, horizon=horizon, scenario_seed=scenario_seed
        )
    k = len(sets.train) or 1
    sizes = generation_sizes(settings, budget, k)  # a bad budget fails before any work
    llm_overrides = {
        "base_url": base_url,
        "model": model,
        "temperature": temperature,
        "replay_only": replay_only,
    }
    from_table = temperature is None and "temperature" in settings.model_fields_set
    table_temperature = settings.temperature if from_table else None  # [evolve] temperature
    prop = make_proposer(
        proposer,
        seed=settings.seed,
        replay=replay,
        llm_config=config,
        llm_overrides=llm_overrides,
        llm_defaults={"temperature": table_temperature},
        cache_dir=RunDir(run_dir).llm_cache_dir,
    )
    client = llm_client(prop)
    if client is not None and client.cache is not None and not client.settings.replay_only:
        check_output_dir(client.cache.directory, "cache_dir")
    llm = client.settings if client else None
    settings = sent_temperature(settings, llm, table_temperature, config)
    preflight_proposer(prop)
    # local: processes, or threads for an LLM proposer (evolve's choice)
    ex = None if executor == "local" else make_executor(executor, settings.workers, ray_address)
    total = sum(sizes)
    console.print(
        escape(f"{sc.city.name} {sc.label} with {prop.label}; run dir {run_dir}"), style="bold"
    )
    meta: dict[str, Any] = {"city": city, "scenario": scenario}
    if horizon is not None:
        meta["horizon"] = horizon
    if scenario_seed is not None:
        meta["scenario_seed"] = scenario_seed
    if held_out is not None:
        console.print(escape(held_out_line(held_out, sizes, budget)))
    elif budget is not None:
        console.print(escape(f"budget {budget}: {len(sizes)} generations of {sizes[0]}"))
    try:
        with interruptible(client):
            result = run_with_progress(
                sc, prop, settings, run_dir, resume, meta, ex, held_out, budget, reposition
            )
    except KeyboardInterrupt:
        raise KeyboardInterrupt(
            f"interrupted after {_count_individuals(run_dir)} of {total} individuals; "
            f"continue with: {rerun_command()}"
        ) from None
    except LLMEndpointDown as e:
        raise ModevolveError(
            f"{e}; the run stopped after {_count_individuals(run_dir)} of {total} individuals; "
            f"once the endpoint answers, continue with: {rerun_command()}"
        ) from None
    finally:
        if ex is not None:
            ex.close()
    s = result.summary
    table = Table(title=escape(f"{s['city']} {s['scenario']}: best evolved vs manual objectives"))
    table.add_column("objective")
    table.add_column("mean wait (min, lower is better)", justify="right")
    if held_out is None:
        table.add_row(escape(f"best evolved ({s['proposer']})"), f"{s['best_mean_wait_min']:.2f}")
        table.add_row("default (paper)", f"{s['default_mean_wait_min']:.2f}")
        table.add_row("first-job-wait", f"{s['first_job_wait_mean_wait_min']:.2f}")
        if "first_job_wait_lp_mean_wait_min" in s:
            table.add_row("first-job-wait + lp", f"{s['first_job_wait_lp_mean_wait_min']:.2f}")
    else:
        held_out_rows(table, dict(s))
    console.print(table)
    console.print(
        escape(
            f"{s['evaluations']} evaluations, {s['llm_calls']} LLM calls, {s['tokens']} tokens, "
            f"error rate {100 * s['error_rate']:.1f}%, {s['wall_s']:.1f} s; "
            f"best objective: {s['best_objective_file']}"
        )
    )
    if "best_reposition_file" in s:
        console.print(escape(f"best repositioning objective: {s['best_reposition_file']}"))
    if json_out:
        write_json_file(json_out, s)
    if s["queries"] and s["error_rate"] >= 1.0:
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(s["errors_by_kind"].items()))
        raise fail(
            f"every one of the {s['queries']} answers failed ({kinds}), so the 'best evolved' "
            "objective is the default objective; see the messages in "
            f"{RunDir(run_dir).individuals_dir}"
        )


def held_out_line(held_out: HeldOut, sizes: tuple[int, ...], budget: int | None) -> str:
    """What the run will search on and spend, in one line."""
    sets = held_out.sets
    k = len(sets.train)
    spend = f"budget {budget}: " if budget is not None else ""
    return (
        f"training on {k} instance(s) of {held_out.shape} (scenario seeds "
        f"{_seeds(sets.train)}), validation {_seeds(sets.validate)}, test "
        f"{_seeds(sets.test)}; {spend}{sum(sizes)} candidates x {k} = {sum(sizes) * k} "
        f"simulations in {len(sizes)} generations"
    )


def _seeds(seeds: tuple[int, ...]) -> str:
    if not seeds:
        return "none"
    return (
        f"{seeds[0]}-{seeds[-1]}"
        if list(seeds) == list(range(seeds[0], seeds[-1] + 1))
        else ",".join(map(str, seeds))
    )


def held_out_rows(table: Table, s: dict[str, Any]) -> None:
    """The held-out table: the returned policy on each set, the manual objectives beside it."""

    def fmt(x: float | None) -> str:
        return "-" if x is None else f"{x:.2f}"

    proposer = s["proposer"]
    table.add_row(
        escape(f"best evolved ({proposer}), training mean"), fmt(s["train_mean_wait_min"])
    )
    table.add_row("best evolved, validation mean", fmt(s["validate_mean_wait_min"]))
    table.add_row("best evolved, test mean", fmt(s["test_mean_wait_min"]))
    table.add_row("default (paper), training mean", fmt(s["default_mean_wait_min"]))
    table.add_row("first-job-wait, training mean", fmt(s["first_job_wait_mean_wait_min"]))
    for name, wait in s.get("test_references", {}).items():
        table.add_row(escape(f"{name}, test mean"), fmt(wait))


def run_with_progress(
    sc: Scenario,
    prop: ObjectiveProposer,
    settings: EvolveSettings,
    run_dir: Path,
    resume: bool,
    meta: dict[str, Any],
    executor: Executor | None = None,
    held_out: HeldOut | None = None,
    budget: int | None = None,
    reposition: str = "none",
) -> EvolveResult:
    """Run `evolve` (on `executor`, default local) with a live status line (generation,
    individuals, best, queries, tokens) on a terminal, and one plain line per generation
    otherwise (logs, CI, pipes)."""

    sizes = generation_sizes(settings, budget, len(held_out.train) if held_out else 1)
    state: dict[str, Any] = {
        "gen": 0,
        "iterations": len(sizes) - 1,
        "done": 0,
        "total": sum(sizes),
        "best": "-",
        "queries": 0,
        "errors": 0,
        "tokens": 0,
    }
    best: list[float] = []
    live = console.is_terminal

    def on_event(e: dict[str, Any]) -> None:
        if e["kind"] == "generation":
            state["gen"] = e["generation"]
        elif e["kind"] in ("individual", "loaded"):  # loaded: finished before a resume
            ind = e["individual"]
            state["done"] += 1
            state["queries"] += ind.n_queries
            state["errors"] += ind.n_errors
            state["tokens"] += ind.tokens
            if ind.mean_wait_min is not None:
                best.append(ind.mean_wait_min)
                state["best"] = f"{min(best):.3f} min"
        elif e["kind"] == "generation_done" and not live:
            console.print(escape(_status_text(state)), soft_wrap=True)
        if live:
            display.update(_status(state))

    kw: dict[str, Any] = {"resume": resume, "executor": executor, "meta": meta}
    kw.update(held_out=held_out, budget=budget)
    if reposition != "none":
        kw["reposition"] = reposition
    if not live:
        return evolve(sc, prop, settings, run_dir, on_event=on_event, **kw)
    with Live(_status(state), console=console, refresh_per_second=4, transient=False) as display:
        return evolve(sc, prop, settings, run_dir, on_event=on_event, **kw)


def report_cmd(run_dir: Annotated[Path, typer.Argument(help="A run directory.")]) -> None:
    """Write report.md and figures for a run directory (an evolution or a bench directory)."""

    if not run_dir.is_dir():
        raise ModevolveError(f"{run_dir}: no such run directory")
    out = report_any(run_dir)
    console.print(escape(f"wrote {out}"))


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


def demo(
    run_dir: RunDirOpt = Path("runs/demo"),
) -> None:
    """The main job on the built-in defaults: the paper's evolution (population 5, 10 iterations)
    with the offline proposer (no LLM) on NYC S2, then its comparison table."""
    check_output_dir(run_dir, "--run-dir")
    if RunDir(run_dir).config_file.exists():
        with RunDir(run_dir).lock():  # never delete a run another process writes
            shutil.rmtree(run_dir)
    evolve_cmd(proposer="offline", run_dir=run_dir, json_out=run_dir / "summary_cli.json")
    report_cmd(run_dir)
    console.print(escape(DEMO_NEXT.format(steps=RunDir(run_dir).best_steps_dir)))
