"""`modevolve evolve` and `modevolve report`: the full method from the command line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.live import Live
from rich.table import Table

from modevolve.evolve import EvolveSettings, Individual, evolve, load_evolve_settings
from modevolve.experiments.report import report_any
from modevolve.proposers.factory import make_proposer
from modevolve.scenarios import resolve_scenario

console = Console()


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


def evolve_cmd(
    city: Annotated[str, typer.Option("--city", "-c")] = "nyc",
    scenario: Annotated[str, typer.Option("--scenario", "-s")] = "S2",
    seed: Annotated[
        int, typer.Option(help="Seed of the search (and of a generated scenario).")
    ] = 0,
    proposer: Annotated[
        str, typer.Option(help="offline (no LLM), llm, replay, or auto (llm if configured).")
    ] = "auto",
    replay: Annotated[
        Path | None, typer.Option(help="Recorded answers for --proposer replay.")
    ] = None,
    population: Annotated[int | None, typer.Option(help="Population size N (paper: 5).")] = None,
    iterations: Annotated[
        int | None, typer.Option(help="Generations after the first (10).")
    ] = None,
    hmcr: Annotated[
        float | None, typer.Option(help="Harmony memory considering rate (0.9).")
    ] = None,
    par: Annotated[float | None, typer.Option(help="Pitch adjustment rate (0.5).")] = None,
    loop: Annotated[str | None, typer.Option(help="closed (query every step) or open.")] = None,
    composition: Annotated[str | None, typer.Option(help="Prompt composition.")] = None,
    temperature: Annotated[float | None, typer.Option(help="LLM temperature (0.9).")] = None,
    semantics: Annotated[str | None, typer.Option(help="paper or online.")] = None,
    workers: Annotated[int | None, typer.Option(help="Parallel evaluations (0: per core).")] = None,
    config: Annotated[
        Path | None, typer.Option(help="TOML with [evolve] and [llm] tables.")
    ] = None,
    base_url: Annotated[str | None, typer.Option(help="LLM endpoint (OpenAI-compatible).")] = None,
    model: Annotated[str | None, typer.Option(help="LLM model name.")] = None,
    replay_only: Annotated[
        bool, typer.Option(help="Never call the endpoint; answers must be in the cache.")
    ] = False,
    run_dir: Annotated[Path, typer.Option(help="Run directory.")] = Path("runs/evolve"),
    resume: Annotated[bool, typer.Option(help="Continue the run in --run-dir.")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the summary JSON.")] = None,
) -> None:
    """Evolve level-1 objectives with harmony search over prompts (the paper's method)."""
    settings = load_evolve_settings(
        config,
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
    sc = resolve_scenario(city, scenario, seed=seed)
    llm_overrides = {
        "base_url": base_url,
        "model": model,
        "temperature": settings.temperature,
        "replay_only": replay_only or None,
    }
    prop = make_proposer(
        proposer,
        seed=seed,
        replay=replay,
        llm_config=config,
        llm_overrides=llm_overrides,
        cache_dir=run_dir / "llm_cache",
    )
    console.print(f"[bold]{sc.city.name} {sc.label}[/bold] with {prop.label}; run dir {run_dir}")
    result = run_with_progress(
        sc, prop, settings, run_dir, resume, {"city": city, "scenario": scenario}
    )
    s = result.summary
    table = Table(title=f"{s['city']} {s['scenario']}: best evolved vs manual objectives")
    table.add_column("objective")
    table.add_column("mean wait (min)", justify="right")
    table.add_row(f"best evolved ({s['proposer']})", f"{s['best_mean_wait_min']:.2f}")
    table.add_row("default (paper)", f"{s['default_mean_wait_min']:.2f}")
    table.add_row("first-job-wait", f"{s['first_job_wait_mean_wait_min']:.2f}")
    console.print(table)
    console.print(
        f"{s['evaluations']} evaluations, {s['llm_calls']} LLM calls, {s['tokens']} tokens, "
        f"error rate {100 * s['error_rate']:.1f}%, {s['wall_s']:.1f} s; "
        f"best objective: {s['best_objective_file']}"
    )
    if json_out:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(s, indent=2) + "\n", encoding="utf-8")


def run_with_progress(sc, prop, settings: EvolveSettings, run_dir: Path, resume: bool, meta):
    """Run `evolve` with a live status line (generation, individuals, best, queries, tokens)."""
    state = {
        "gen": 0,
        "iterations": settings.iterations,
        "done": 0,
        "total": settings.population * (settings.iterations + 1),
        "best": "-",
        "queries": 0,
        "errors": 0,
        "tokens": 0,
    }
    best: list[float] = []
    with Live(_status(state), console=console, refresh_per_second=4, transient=False) as live:

        def on_event(e: dict[str, Any]) -> None:
            if e["kind"] == "generation":
                state["gen"] = e["generation"]
                state["done"] += e["size"] - e["todo"]
            elif e["kind"] == "individual":
                ind: Individual = e["individual"]
                state["done"] += 1
                state["queries"] += ind.n_queries
                state["errors"] += ind.n_errors
                state["tokens"] += ind.tokens
                if ind.mean_wait_min is not None:
                    best.append(ind.mean_wait_min)
                    state["best"] = f"{min(best):.3f} min"
            live.update(_status(state))

        return evolve(sc, prop, settings, run_dir, resume=resume, meta=meta, on_event=on_event)


def report_cmd(run_dir: Annotated[Path, typer.Argument(help="A run directory.")]) -> None:
    """Write report.md and figures for a run directory (an evolution or a bench directory)."""
    out = report_any(run_dir)
    console.print(f"wrote {out}")
