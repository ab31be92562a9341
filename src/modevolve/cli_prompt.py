"""`modevolve prompt ...`: print the prompt the LLM gets at a decision step (and an offline answer).

Only argument parsing and printing; the work is in `modevolve.prompts` and `modevolve.proposers`.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer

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
from modevolve.scenarios import resolve_scenario

prompt_app = typer.Typer(
    help="The prompts of the LLM-optimizer protocol (P_sys, P_geo, P_model, ..., W1/W2/W3).",
    no_args_is_help=True,
)
F = TypeVar("F", bound=Callable[..., Any])


def _friendly(fn: F) -> F:
    """Print a `ModevolveError` or a bad option value as one line on stderr; exit status 2."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except (ModevolveError, ValueError) as e:
            typer.echo(f"error: {e}", err=True)
            raise typer.Exit(2) from None

    return wrapper  # type: ignore[return-value]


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
@_friendly
def prompt_show(
    city: Annotated[str, typer.Option("--city", "-c", help="nyc, chicago, or a folder.")] = "nyc",
    scenario: Annotated[
        str, typer.Option("--scenario", "-s", help="S1..S9, P.._C.._T.., or an instance dir.")
    ] = "S2",
    step: Annotated[int, typer.Option(help="Decision step (earlier steps planned greedily).")] = 0,
    operator: Annotated[str, typer.Option("--operator", "-o", help="W1, W2 or W3.")] = "W1",
    composition: Annotated[
        str, typer.Option(help=f"One of {', '.join(COMPOSITIONS)}.")
    ] = DEFAULT_COMPOSITION,
    semantics: Annotated[str, typer.Option(help="paper or online.")] = "paper",
    seed: Annotated[int, typer.Option(help="Seed of a generated scenario.")] = 0,
    parent: Annotated[
        Path | None,
        typer.Option(help="File with the parent's objective code (W2/W3; default objective)."),
    ] = None,
    fitness: Annotated[
        float | None, typer.Option(help="The parent's fitness (total passenger wait, s).")
    ] = None,
    feedback: Annotated[
        str | None, typer.Option(help="Checker message on the previous answer.")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the messages as JSON.")] = False,
    offline_answer: Annotated[
        bool, typer.Option(help="Also print the offline proposer's answer (seed 0).")
    ] = False,
) -> None:
    """Print the prompt of a decision step (for W2/W3 the parent defaults to the default
    objective, its fitness unknown), then the estimated tokens of each block."""
    sc = resolve_scenario(city, scenario, seed=seed)
    state = state_at_step(sc, step, semantics=semantics)
    par: ParentInfo | None = None
    if operator in ("W2", "W3"):
        if parent is None:
            code, desc = DEFAULT_OBJECTIVE_CODE, DEFAULT_OBJECTIVE_DESCRIPTION
        else:
            if not parent.is_file():
                raise ModevolveError(f"{parent}: no such file")
            code, desc = parent.read_text(encoding="utf-8"), f"from {parent.name}"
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
