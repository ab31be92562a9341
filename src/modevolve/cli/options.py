"""The options that several `modevolve` commands take, declared once with one help text each.

Each alias is `Annotated[type, typer.Option(...)]`; a command gives the default in its signature.
An option that a config file may also set has a `Maybe...` alias (None: not given). Help texts are
rich markup: a literal `[` is written `\\[`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from modevolve.registry import MANUAL_OBJECTIVE_NAMES, METHODS


def finite(value: float | None) -> float | None:
    """The callback of a float option without a settings model: nan and inf are refused."""
    if value is not None and not math.isfinite(value):
        raise typer.BadParameter(f"must be a finite number, got {value}")
    return value


# -- where: city, scenario, seed ------------------------------------------------------------------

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
    typer.Option(
        "--scenario",
        "-s",
        help="S1..S9, a name like P65_C80_T600 or DAY_P20000_C400, or an instance dir.",
    ),
]
MaybeScenarioOpt = Annotated[
    str | None,
    typer.Option(
        "--scenario",
        "-s",
        help="S1..S9, a name like P65_C80_T600 or DAY_P20000_C400, or an instance dir "
        "(default S2; a steps "
        "folder's own scenario).",
    ),
]
SEED_HELP = "Seed of the run (search, training) and of a generated scenario."
SeedOpt = Annotated[int, typer.Option(help=SEED_HELP)]
MaybeSeedOpt = Annotated[int | None, typer.Option(help=f"{SEED_HELP} (default 0)")]
HorizonOpt = Annotated[
    int | None, typer.Option(help="Horizon T in seconds (instance dirs without scenario.json).")
]
ScenarioSeedOpt = Annotated[
    int | None,
    typer.Option(
        help="Draw the instance of --scenario's shape with this seed (S2 with 3: P65_C80_T600 "
        "generated with seed 3), apart from --seed, the method's own randomness.",
    ),
]

# -- held-out evaluation: instance sets and the budget (modevolve.instance_sets) ---------------

TrainSeedsOpt = Annotated[
    str | None,
    typer.Option(
        help="Scenario seeds of --scenario's shape to search on (0-4, 7 or 0-4,9); the fitness "
        "is the mean over them, the same instances for every candidate."
    ),
]
ValidateSeedsOpt = Annotated[
    str | None,
    typer.Option(help="Scenario seeds that pick the returned policy among the best candidates."),
]
TestSeedsOpt = Annotated[
    str | None,
    typer.Option(help="Scenario seeds the returned policy is scored on (never for selection)."),
]
BudgetOpt = Annotated[
    int | None,
    typer.Option(
        help="Simulations of one training instance the search may use (a candidate on K "
        "training instances costs K)."
    ),
]

# -- how: semantics, method, level 1 ---------------------------------------------------------------

SEMANTICS_HELP = "paper or online."
SemanticsOpt = Annotated[str, typer.Option(help=SEMANTICS_HELP)]
MaybeSemanticsOpt = Annotated[str | None, typer.Option(help=SEMANTICS_HELP)]
MethodOpt = Annotated[str, typer.Option(help=f"One of: {', '.join(METHODS)}.")]
MaybePresetOpt = Annotated[
    str | None,
    typer.Option(help="paper (batch level 1, default) or best (level 1 in rounds)."),
]
ObjectiveOpt = Annotated[
    str,
    typer.Option(
        help=f"Level-1 objective: {', '.join(MANUAL_OBJECTIVE_NAMES)}, or a file of objective code."
    ),
]
BackendOpt = Annotated[str, typer.Option(help="MILP backend: highs or gurobi.")]
Level1Opt = Annotated[
    str,
    typer.Option(
        help="Level-1 route: auto (by the objective's structure), milp (always the MILP) "
        "or assignment (the exact assignment route; an error where it cannot apply)."
    ),
]
COMPOSITION_HELP = "Prompt composition (modevolve prompt list shows them)."
CompositionOpt = Annotated[str, typer.Option(help=COMPOSITION_HELP)]
MaybeCompositionOpt = Annotated[str | None, typer.Option(help=COMPOSITION_HELP)]

# -- the search (evolve; an [evolve] table of a config file may set them too) ----------------------

MaybePopulationOpt = Annotated[int | None, typer.Option(help="Population size N (paper: 5).")]
MaybeIterationsOpt = Annotated[int | None, typer.Option(help="Generations after the first (10).")]
MaybeHmcrOpt = Annotated[float | None, typer.Option(help="Harmony memory considering rate (0.9).")]
MaybeParOpt = Annotated[float | None, typer.Option(help="Pitch adjustment rate (0.5).")]
MaybeLoopOpt = Annotated[str | None, typer.Option(help="closed (query every step) or open.")]
MaybeTemperatureOpt = Annotated[float | None, typer.Option(help="LLM temperature (0.9).")]

# -- who proposes: proposer and LLM ----------------------------------------------------------------

ProposerOpt = Annotated[
    str,
    typer.Option(
        help="Who writes the objectives: offline (no LLM), llm, auto (llm if configured), "
        "or replay (evolve: recorded answers)."
    ),
]
LLMConfigOpt = Annotated[
    Path | None,
    typer.Option("--llm-config", help="TOML with an \\[llm] table (for --proposer llm)."),
]
ConfigOpt = Annotated[
    Path | None,
    typer.Option("--config", help="TOML with an \\[llm] table (and \\[evolve] for evolve)."),
]
BaseUrlOpt = Annotated[
    str | None,
    typer.Option(
        "--base-url", help="LLM endpoint: an OpenAI-compatible API root (http://host:8000/v1)."
    ),
]
LLMModelOpt = Annotated[str | None, typer.Option("--model", help="LLM model name.")]

# -- parallelism and output ------------------------------------------------------------------------

WORKERS_HELP = "Parallel workers (0: one per CPU core)."
WorkersOpt = Annotated[int, typer.Option(help=WORKERS_HELP)]
MaybeWorkersOpt = Annotated[int | None, typer.Option(help=WORKERS_HELP)]
RunDirOpt = Annotated[Path, typer.Option(help="Run directory.")]
JsonFileOpt = Annotated[
    Path | None, typer.Option("--json", help="Write the summary as JSON to this file.")
]
JsonFlagOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of text.")]


# -- experiments: how runs are spread ---------------------------------------------------------

ExecutorOpt = Annotated[
    str, typer.Option(help="local (processes), serial (in-process) or ray: how runs are spread.")
]
RayAddressOpt = Annotated[
    str | None, typer.Option(help="Join this Ray cluster (default: a local Ray instance).")
]
