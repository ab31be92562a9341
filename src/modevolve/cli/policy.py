"""`modevolve simulate --objective RUN_DIR`: a run's policy applied to any instance of its city.

The policy (`evolve.policy`, docs/policies.md) is the best individual's genes re-queried on the
new instance's live state with the run's proposer, semantics, interval and preset; the offline
proposer answers for free, an LLM's calls are counted and printed. `RUN_DIR/best/steps` stays
the exact replay of the instance the run was trained on.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.markup import escape

from modevolve.cities import load_city
from modevolve.cli.common import resolve_city_scenario, write_json_file
from modevolve.cli.errors import err
from modevolve.cli.progress import sim_progress
from modevolve.errors import ModevolveError
from modevolve.evolve.policy import Policy, apply_policy, read_policy
from modevolve.evolve.rundir import RunDir
from modevolve.proposers import ObjectiveProposer
from modevolve.proposers.factory import make_proposer
from modevolve.provenance import provenance
from modevolve.sim import SimSettings, check_invariants, peak_rss_mb

console = Console()


def _shape(run: RunDir) -> str:
    config = run.read_config()
    return str(config.get("shape") or config["meta"].get("scenario") or config["scenario"]["name"])


def _proposer(policy: Policy, run: RunDir, asked: str) -> ObjectiveProposer:
    """The run's proposer: offline again, or the LLM (its reply cache first)."""
    if policy.offline:
        if asked not in ("auto", "offline"):
            raise ModevolveError(
                f"--proposer {asked}: the policy of {run.root} was evolved with the offline "
                "proposer, which it re-queries at every step; drop --proposer"
            )
        return make_proposer("offline", seed=policy.settings.seed)
    if asked == "offline":
        raise ModevolveError(
            f"--proposer offline: the policy of {run.root} re-queries its run's LLM "
            f"({policy.proposer}) at every step; configure that endpoint instead"
        )
    return make_proposer(
        "llm",
        seed=policy.settings.seed,
        llm_overrides={"temperature": policy.settings.temperature},  # as the run sent it
        cache_dir=run.llm_cache_dir,
    )


def simulate_policy(
    objective: str,
    *,
    city: str | None,
    scenario: str | None,
    seed: int | None,
    scenario_seed: int | None,
    horizon: int | None,
    given: dict[str, object],
    proposer: str,
    tie_seed: int | None,
    ties: int,
    check: bool,
    json_out: Path | None,
    records: Path | None,
    print_result: Callable[[dict[str, Any]], None],
    tie_spread: Callable[[list[float]], dict[str, Any]],
) -> None:
    """Apply the policy of the run in `objective` to one instance and report it as `simulate`
    does. `given`: the options a policy takes from its run (semantics, preset, interval,
    backend, level1, reposition), which must then agree with it."""
    run = RunDir(Path(objective))
    policy = read_policy(run.root)
    settings = policy.settings
    gene = run.best_reposition_file if run.best_reposition_file.is_file() else None
    recorded = {
        "--semantics": settings.semantics,
        "--preset": settings.preset,
        "--interval": SimSettings(settings.semantics, settings.interval).step_s,
        "--backend": "highs",
        "--level1": "auto",
        "--reposition": "none" if gene is None else f"evolved ({gene})",
    }
    for option, value in given.items():
        want = recorded[option]
        if value is not None and value != want:
            raise ModevolveError(
                f"{option} {value}: a policy applies as its run evolved it (its "
                f"{option.lstrip('-')} is {want}; {policy.origin}); drop {option}"
            )
    if city is not None and load_city(city).source != load_city(policy.city).source:
        raise ModevolveError(
            f"--city {city}: the policy of {objective} was evolved for {policy.city}; it "
            f"applies to instances of that city (drop --city or pass --city {policy.city})"
        )
    spec = scenario or _shape(run)
    sc = resolve_city_scenario(
        policy.city, spec, seed=seed or 0, horizon=horizon, scenario_seed=scenario_seed
    )
    prop = _proposer(policy, run, proposer)
    console.print(
        escape(
            f"applying the policy of {objective} (individual {policy.task.individual}, "
            f"{policy.proposer}) to {sc.city.name} {sc.label}"
            + (f" scenario seed {scenario_seed}" if scenario_seed is not None else "")
            + f", {settings.semantics} semantics, preset {settings.preset}"
        ),
        soft_wrap=True,
    )
    with sim_progress(err):
        applied = apply_policy(policy, sc, prop, tie_seed=tie_seed, reposition=gene)
    result = applied.result
    if check:
        problems = check_invariants(result)
        if problems:
            raise ModevolveError(f"invariant violated: {problems[0]} (+{len(problems) - 1})")
    summary: dict[str, Any] = dict(result.metrics)
    summary["method"] = "evolved policy"
    summary.update(
        policy=str(objective),
        policy_individual=policy.task.individual,
        proposer=policy.proposer,
        queries=applied.queries,
        llm_calls=applied.llm_calls,
        tokens=applied.tokens,
        peak_rss_mb=peak_rss_mb(),
    )
    if gene is not None:
        summary["reposition"] = "evolved"
    if scenario_seed is not None:
        summary["scenario_seed"] = scenario_seed
    print_result(summary)
    console.print(
        f"{applied.queries} queries, {applied.llm_calls} LLM calls, {applied.tokens} tokens"
    )
    if ties > 0:
        with sim_progress(err):
            waits = [
                apply_policy(policy, sc, prop, tie_seed=k).result.mean_wait_min for k in range(ties)
            ]
        spread = tie_spread(waits)
        summary["ties"] = spread
        console.print(
            f"over {ties} tie seeds: mean {spread['mean']:.2f} min, sd {spread['sd']:.2f}, "
            f"min {spread['min']:.2f}, max {spread['max']:.2f}"
        )
    if records:
        result.write_records_csv(records)
        console.print(escape(f"records written to {records}"))
    if json_out:
        write_json_file(json_out, {**summary, "provenance": provenance()})
        console.print(escape(f"summary written to {json_out}"))


__all__ = ["simulate_policy"]
