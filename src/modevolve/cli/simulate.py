"""`modevolve simulate`: one scenario, one method, the passengers' waiting times."""

from __future__ import annotations

import statistics
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from modevolve.cli.common import (
    check_output_file,
    preflight_llm,
    resolve_city_scenario,
    write_json_file,
)
from modevolve.cli.errors import err
from modevolve.cli.options import (
    BackendOpt,
    CityOpt,
    HorizonOpt,
    JsonFileOpt,
    Level1Opt,
    MethodOpt,
    ObjectiveOpt,
    ProposerOpt,
    ScenarioOpt,
    SeedOpt,
    SemanticsOpt,
)
from modevolve.cli.progress import sim_progress
from modevolve.errors import ModevolveError
from modevolve.llm import load_settings
from modevolve.methods import MANUAL_OBJECTIVE_NAMES, METHODS, make_planner, run_method
from modevolve.objective_code import ObjectiveCodeError, parse_answer
from modevolve.registry import REGISTRY
from modevolve.sim import check_invariants, simulate
from modevolve.solvers import require_backend

console = Console()


def simulate_cmd(
    city: CityOpt = None,
    scenario: ScenarioOpt = "S2",
    seed: SeedOpt = 0,
    horizon: HorizonOpt = None,
    method: MethodOpt = "two-level",
    objective: ObjectiveOpt = "default",
    semantics: SemanticsOpt = "paper",
    interval: Annotated[
        int | None, typer.Option(help="Decision interval in s (default 300 paper, 30 online).")
    ] = None,
    tie_seed: Annotated[
        int | None, typer.Option(help="Perturb level-1 costs below their resolution (ties).")
    ] = None,
    ties: Annotated[
        int, typer.Option(help="Repeat over K tie seeds and report mean, sd, min, max.")
    ] = 0,
    backend: BackendOpt = "highs",
    level1: Level1Opt = "auto",
    model: Annotated[
        str | None, typer.Option(help="A saved Full RL table / RL-Seq policy (else trained).")
    ] = None,
    proposer: ProposerOpt = "auto",
    json_out: JsonFileOpt = None,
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
        require_backend(backend)
        _precheck_objective_file(objective)
    elif backend != "highs" or objective != "default":
        used = "--backend" if backend != "highs" else "--objective"
        raise ModevolveError(f"{used} applies to --method two-level only, not {method!r}")
    if REGISTRY[method].searches and proposer != "offline":
        llm = load_settings()
        if llm.configured():
            preflight_llm(llm)
    sc = resolve_city_scenario(city, scenario, seed=seed, horizon=horizon)
    two_level = {"objective": objective, "backend": backend, "level1": level1}
    run = (sc, method, semantics, interval, seed, model, proposer)
    with sim_progress(err):  # a long run shows its progress on stderr
        result, extra = _simulate_once(*run, tie_seed, two_level, check)
    summary = dict(result.metrics)
    summary.update(extra)
    print_result(summary)
    if ties > 0:
        with sim_progress(err):
            waits = [
                _simulate_once(*run, k, two_level, check)[0].mean_wait_min for k in range(ties)
            ]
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

    extra: dict[str, Any] = {}
    if REGISTRY[method].searches:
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
