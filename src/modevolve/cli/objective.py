"""`modevolve objective ...`: check an LLM objective answer and summarise what it compiles to.

The default compile context is the first decision step of the shipped NYC S2 instance: requests
with time < 300 s, all vehicles, the city's int-cast travel times (`city.tt`, as the paper's code
uses them), M = 10**5 (`DEFAULT_M`), and one binary solver variable per (taxi, passenger) pair.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any, cast

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from modevolve.cli.common import resolve_city_scenario
from modevolve.cli.errors import GuardedGroup
from modevolve.cli.options import CityOpt, JsonFlagOpt, ScenarioOpt
from modevolve.errors import ModevolveError
from modevolve.objective_code import (
    DEFAULT_M,
    Algebra,
    ObjectiveCodeError,
    ObjectiveContext,
    SolverAlgebra,
    Verdict,
    parse_answer,
    solver_variables,
)
from modevolve.solvers import describe
from modevolve.userfiles import read_text

objective_app = typer.Typer(
    cls=GuardedGroup,
    help="LLM objective answers: extract, check and compile them (never executed).",
    no_args_is_help=True,
)

_KINDS = (
    ("linear_terms", "linear"),
    ("binary_products", "y*y"),
    ("mixed_products", "y*max_"),
    ("squares", "sq"),
    ("max_terms", "max_"),
    ("min_terms", "min_"),
    ("abs_terms", "abs_"),
)


def _read(file: str) -> str:
    if file == "-":
        return sys.stdin.read()
    return read_text(Path(file))


def default_context(
    city: str | None = None, scenario: str = "S2", before: int = 300
) -> ObjectiveContext:
    """The first decision step of a scenario (requests before `before` seconds; default NYC S2)."""

    sc = resolve_city_scenario(city, scenario)
    return ObjectiveContext.from_scenario(sc, before=before, M=DEFAULT_M)


def check_file_text(text: str, context: ObjectiveContext) -> tuple[Verdict, dict[str, Any]]:
    """Verdict and a JSON-ready report for one answer compiled against `context`."""

    report: dict[str, Any] = {
        "context": {"taxis": len(context.taxis), "passengers": len(context.passengers)}
    }
    try:
        program = parse_answer(text)
    except ObjectiveCodeError as exc:
        return exc.verdict, report
    report["format"] = program.format
    report["description"] = program.description
    model, y = solver_variables(context)
    # `SolverAlgebra.leaf_types` is inferred as frozenset[type[Var]]; it is an `Algebra`.
    algebra = cast("Algebra", SolverAlgebra())
    verdict, built = program.verdict_and_build(context.with_y(y), algebra)
    if built is not None:
        try:
            model.set_objective(built.expr, "max" if built.sense == "maximize" else "min")
            model.compile()
        except ModevolveError as exc:
            verdict = Verdict.failure("solver", str(exc), notes=verdict.notes)
        report["sense"] = built.sense
        report["summary"] = dict(built.summary) if built.summary else {"constant": built.expr}
        report["components"] = [
            {"name": c.name, "weight": c.weight, "terms": _terms(c.expr)} for c in built.components
        ]
    return verdict, report


def _terms(expr: Any) -> dict[str, float]:

    try:
        return dict(describe(expr).as_dict())
    except (TypeError, ValueError):
        return {}


@objective_app.command("check")
def check(
    file: Annotated[str, typer.Argument(help="The raw answer file, or - for stdin.")],
    as_json: JsonFlagOpt = False,
    city: CityOpt = None,
    scenario: ScenarioOpt = "S2",
    before: Annotated[int, typer.Option("--before", help="Requests with time < this.")] = 300,
) -> None:
    """Extract, check and compile one answer; exit 0 if accepted, 1 if refused."""
    text = _read(file)
    if not text.strip():
        where = "stdin" if file == "-" else file
        raise ModevolveError(
            f"{where} is empty: give the saved answer of an LLM, or objective code "
            "(def dynamic_obj_func(self): ...)"
        )
    context = default_context(city, scenario, before)
    verdict, report = check_file_text(text, context)
    if as_json:
        payload = {**verdict.to_dict(), **report}
        typer.echo(json.dumps(payload, default=str))
        raise typer.Exit(0 if verdict.ok else 1)
    _print(Console(), verdict, report)
    raise typer.Exit(0 if verdict.ok else 1)


def _print(console: Console, verdict: Verdict, report: dict[str, Any]) -> None:
    ctx = report["context"]
    if verdict.ok:
        console.print(f"[bold green]OK[/] ({escape(str(report.get('format', '?')))} answer)")
    else:
        console.print(f"[bold red]REFUSED[/] {escape(f'[{verdict.error_kind}] {verdict.message}')}")
        if verdict.message_llm and verdict.message_llm not in verdict.message:
            console.print(escape(f"  for the LLM: {verdict.message_llm}"))
    for note in verdict.notes:
        console.print(escape(f"  note: {note}"))
    if report.get("description"):
        console.print(escape(f"description: {report['description']}"))
    summary = report.get("summary")
    if summary is None:
        return
    console.print(
        f"compiled against {ctx['taxis']} taxis x {ctx['passengers']} passengers, "
        f"{report.get('sense', 'minimize')}"
    )
    table = Table("term", "weight", *[label for _, label in _KINDS], "const")
    table.add_row(
        "total",
        "",
        *[str(int(summary.get(k, 0))) for k, _ in _KINDS],
        f"{float(summary.get('constant', 0)):g}",
    )
    for comp in report.get("components", []):
        terms = comp["terms"]
        weight = "?" if comp["weight"] is None else f"{comp['weight']:g}"
        table.add_row(
            escape(str(comp["name"])),
            weight,
            *[str(int(terms.get(k, 0))) for k, _ in _KINDS],
            f"{float(terms.get('constant', 0)):g}",
        )
    console.print(table)
