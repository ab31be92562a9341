"""`modevolve prompt ...`: print the prompt the LLM gets at a decision step (and an offline answer).

Only argument parsing and printing; the work is in `modevolve.prompts` and `modevolve.proposers`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from modevolve.cli.common import resolve_city_scenario
from modevolve.cli.errors import GuardedGroup
from modevolve.cli.options import (
    CityOpt,
    CompositionOpt,
    JsonFlagOpt,
    ScenarioOpt,
    SeedOpt,
    SemanticsOpt,
    finite,
)
from modevolve.errors import ModevolveError
from modevolve.prompts import (
    COMPOSITIONS,
    DEFAULT_COMPOSITION,
    DEFAULT_OBJECTIVE_CODE,
    DEFAULT_OBJECTIVE_DESCRIPTION,
    OPERATORS,
    TOKEN_ESTIMATE_LABEL,
    ParentInfo,
    Prompt,
    build_prompt,
    state_at_step,
)
from modevolve.proposers import OfflineProposer, ProposalRequest
from modevolve.sim import check_semantics
from modevolve.userfiles import read_text


class PromptGroup(GuardedGroup):
    """`modevolve prompt`: a bad option value (a ValueError of `modevolve.prompts`) is a user
    error too."""

    user_errors = (ValueError,)


prompt_app = typer.Typer(
    cls=PromptGroup,
    help="The prompts of the LLM-optimizer protocol (P_sys, P_geo, P_model, ..., W1/W2/W3).",
    no_args_is_help=True,
)


def token_table(prompt: Prompt) -> str:
    """The estimated tokens of each block of `prompt` and their total, as printed by `show`."""
    counts = prompt.token_estimates()
    width = max(len("total"), *(len(name) for name in counts))
    rows = [f"{name.ljust(width)}  {n:>6}" for name, n in counts.items()]
    rows.append(f"{'total'.ljust(width)}  {sum(counts.values()):>6}")
    return f"\n=== {TOKEN_ESTIMATE_LABEL} ===\n" + "\n".join(rows) + "\n"


@prompt_app.command("list")
def prompt_list() -> None:
    """List the compositions and operators."""
    for name, blocks in COMPOSITIONS.items():
        mark = " (default)" if name == DEFAULT_COMPOSITION else ""
        typer.echo(f"composition {name}{mark}: blocks {', '.join(blocks)}")
    typer.echo(f"operators: {', '.join(OPERATORS)}")


@prompt_app.command("show")
def prompt_show(
    city: CityOpt = None,
    scenario: ScenarioOpt = "S2",
    step: Annotated[int, typer.Option(help="Decision step (earlier steps planned greedily).")] = 0,
    operator: Annotated[str, typer.Option("--operator", "-o", help="W1, W2 or W3.")] = "W1",
    composition: CompositionOpt = DEFAULT_COMPOSITION,
    semantics: SemanticsOpt = "paper",
    seed: SeedOpt = 0,
    parent: Annotated[
        Path | None,
        typer.Option(help="File with the parent's objective code (W2/W3; default objective)."),
    ] = None,
    fitness: Annotated[
        float | None,
        typer.Option(help="The parent's fitness (total passenger wait, s).", callback=finite),
    ] = None,
    feedback: Annotated[
        str | None, typer.Option(help="Checker message on the previous answer.")
    ] = None,
    as_json: JsonFlagOpt = False,
    offline_answer: Annotated[
        bool, typer.Option(help="Also print the offline proposer's answer (seed 0).")
    ] = False,
) -> None:
    """Print the prompt of a decision step (for W2/W3 the parent defaults to the default
    objective, its fitness unknown), then the estimated tokens of each block."""
    sc = resolve_city_scenario(city, scenario, seed=seed)
    state = state_at_step(sc, step, semantics=check_semantics(semantics))
    par: ParentInfo | None = None
    if operator in ("W2", "W3"):
        if parent is None:
            code, desc = DEFAULT_OBJECTIVE_CODE, DEFAULT_OBJECTIVE_DESCRIPTION
        else:
            if not parent.is_file():
                raise ModevolveError(f"{parent}: no such file")
            code, desc = read_text(parent), f"from {parent.name}"
        par = ParentInfo(code, fitness, desc, n_passengers=len(sc.requests))
    prompt = build_prompt(
        state, composition=composition, operator=operator, parent=par, feedback=feedback
    )
    if as_json:
        doc = {
            "blocks": list(prompt.blocks),
            "messages": prompt.messages,
            "tokens": prompt.token_estimates(),
            "tokens_note": TOKEN_ESTIMATE_LABEL,
        }
        typer.echo(json.dumps(doc, indent=2))
    else:
        typer.echo(prompt.text(), nl=False)
        typer.echo(token_table(prompt), nl=False)
    if offline_answer:
        req = ProposalRequest(prompt, state, operator, par, individual=0, step=state.step)
        answer = OfflineProposer(0).propose(req)
        typer.echo(f"\n=== answer ({answer.proposer}) ===\n{answer.text}")
