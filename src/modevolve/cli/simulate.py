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
    check_output_dir,
    check_output_file,
    preflight_llm,
    resolve_city_scenario,
    write_json_file,
)
from modevolve.cli.errors import err
from modevolve.cli.options import (
    BackendOpt,
    BudgetOpt,
    CityOpt,
    HorizonOpt,
    JsonFileOpt,
    Level1Opt,
    MaybePresetOpt,
    MaybeScenarioOpt,
    MaybeSeedOpt,
    MaybeSemanticsOpt,
    MethodOpt,
    ObjectiveOpt,
    ProposerOpt,
    ScenarioSeedOpt,
    TestSeedsOpt,
    TrainSeedsOpt,
    ValidateSeedsOpt,
)
from modevolve.cli.progress import sim_progress
from modevolve.cli.simulate_sets import (
    is_priority_policy,
    load_priority_policy,
    print_sets,
    refuse_sets,
    set_extra,
    set_task,
    write_policy,
)
from modevolve.dispatch.presets import PRESETS, Preset
from modevolve.dispatch.replay_manifest import ReplayManifest, agree, read_manifest
from modevolve.errors import ModevolveError
from modevolve.instance_sets import InstanceSets
from modevolve.provenance import provenance
from modevolve.registry import (
    MANUAL_OBJECTIVE_NAMES,
    METHODS,
    REGISTRY,
    REPOSITIONS,
    PlannerRequest,
    run_method,
    search_planner,
    with_reposition,
)
from modevolve.runlayout import RunLayout
from modevolve.scenarios import check_seed
from modevolve.sim import (
    COMPACT_MIN_REQUESTS,
    Semantics,
    SimSettings,
    check_invariants,
    compact_records,
    is_semantics,
    peak_rss_mb,
    simulate,
)
from modevolve.solvers import require_backend
from modevolve.userfiles import read_text

console = Console()


def simulate_cmd(
    city: CityOpt = None,
    scenario: MaybeScenarioOpt = None,
    seed: MaybeSeedOpt = None,
    scenario_seed: ScenarioSeedOpt = None,
    horizon: HorizonOpt = None,
    method: MethodOpt = "two-level",
    objective: ObjectiveOpt = "default",
    semantics: MaybeSemanticsOpt = None,
    preset: MaybePresetOpt = None,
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
    reposition: Annotated[
        str | None,
        typer.Option(
            help=f"Move idle taxis: {', '.join(REPOSITIONS)}, or a FILE of repositioning "
            "objective code (docs/repositioning.md). Default: none, or the evolved "
            "repositioning of a run's policy (--objective RUN_DIR)."
        ),
    ] = None,
    train_seeds: TrainSeedsOpt = None,
    validate_seeds: ValidateSeedsOpt = None,
    test_seeds: TestSeedsOpt = None,
    budget: BudgetOpt = None,
    save_policy: Annotated[
        Path | None,
        typer.Option(
            help="FunSearch/EoH: save the returned priority function (the policy) to this "
            "folder; --objective DIR applies it to any instance."
        ),
    ] = None,
) -> None:
    """Simulate one scenario with one method and report the passengers' waiting times.

    A steps folder (`--objective RUN_DIR/best/steps`) replays with its run's semantics, preset,
    interval and scenario (its `replay.json`); an option that contradicts them is an error. An
    objective file or folder is never replaced by the default objective: a step where it is
    refused is an error (exit 2) with the checker's verdict.

    FunSearch / EoH on instance sets: `--train-seeds A-B` (fitness: the mean over those
    instances of `--scenario`'s shape), `--validate-seeds` (picks the returned priority
    function), `--test-seeds` (scores it), `--budget N` (simulations of one training
    instance). `--objective DIR` with a folder of `--save-policy DIR` simulates that priority
    function on the scenario given (default: the shape it was searched on)."""
    check_output_file(json_out, "--json")
    check_output_file(records, "--records")
    if method not in METHODS:
        raise ModevolveError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    sets = InstanceSets.from_options(train_seeds, validate_seeds, test_seeds)
    if (sets.active or budget is not None or save_policy) and not REGISTRY[method].searches:
        raise refuse_sets(method)
    if save_policy is not None:
        check_output_dir(save_policy, "--save-policy")
    policy = (
        load_priority_policy(objective)
        if method == "two-level" and is_priority_policy(objective)
        else None
    )
    given_reposition, reposition = reposition, reposition or "none"
    if policy is not None and (
        preset
        or backend != "highs"
        or level1 != "auto"
        or ties
        or tie_seed is not None
        or reposition != "none"
    ):
        raise ModevolveError(
            f"--objective {objective} is a saved priority function (greedy matching by score): "
            "--preset, --backend, --level1, --ties, --tie-seed and --reposition do not apply"
        )
    if ties < 0:
        raise ModevolveError(f"--ties must be >= 0, got {ties}")
    if reposition not in REPOSITIONS:
        _precheck_reposition_file(reposition)
    if tie_seed is not None:
        check_seed(tie_seed, "--tie-seed")
    if ties and method != "two-level":
        raise ModevolveError("--ties applies to --method two-level only")
    if method == "two-level" and _is_policy_run(objective):
        from modevolve.cli.policy import simulate_policy  # only to apply a run's policy

        taken: dict[str, object] = {"--semantics": semantics, "--preset": preset}
        taken.update({"--interval": interval, "--backend": backend, "--level1": level1})
        taken["--reposition"] = given_reposition  # an explicit `none` must agree with the run
        simulate_policy(
            objective,
            city=city,
            scenario=scenario,
            seed=seed,
            scenario_seed=scenario_seed,
            horizon=horizon,
            given=taken,
            proposer=proposer,
            tie_seed=tie_seed,
            ties=ties,
            check=check,
            json_out=json_out,
            records=records,
            print_result=print_result,
            tie_spread=tie_spread,
        )
        return
    given: Semantics | None = None
    if semantics is not None:
        if not is_semantics(semantics):
            raise ModevolveError(f"--semantics must be paper or online, got {semantics!r}")
        given = semantics
    if preset is not None and preset not in PRESETS:
        raise ModevolveError(f"--preset must be {' or '.join(PRESETS)}, got {preset!r}")
    chosen: Preset | None = PRESETS[preset] if preset is not None else None
    if method == "two-level":
        if policy is None:
            require_backend(backend)
            _precheck_objective_file(objective)
    elif backend != "highs" or objective != "default" or preset is not None:
        used = "--backend" if backend != "highs" else "--objective"
        used = "--preset" if preset is not None else used
        raise ModevolveError(f"{used} applies to --method two-level only, not {method!r}")
    if REGISTRY[method].searches and proposer != "offline":
        from modevolve.llm import load_settings  # only a search method may call an LLM

        llm = load_settings()
        if llm.configured():
            preflight_llm(llm)
    manifest = _manifest_of(objective) if method == "two-level" and policy is None else None
    how: Semantics
    if policy is not None:
        how = given or policy.semantics
        interval = interval if interval is not None or how != policy.semantics else policy.interval
        folder = scenario is not None and Path(scenario).is_dir()  # runs in its own city
        sc = resolve_city_scenario(
            city or (None if folder else policy.city),
            scenario or policy.shape,
            seed=seed or 0,
            horizon=horizon,
            scenario_seed=scenario_seed,
        )
    elif manifest is None:
        how = given or "paper"
        sc = resolve_city_scenario(
            city, scenario or "S2", seed=seed or 0, horizon=horizon, scenario_seed=scenario_seed
        )
    else:
        if scenario_seed is not None:
            raise ModevolveError(
                f"--scenario-seed: the steps folder {objective} replays exactly the instance "
                "its run was evolved on; to apply a run's policy to another instance pass its "
                "run directory (--objective RUN_DIR)"
            )
        agree(manifest, "--semantics", given, manifest.semantics)
        agree(manifest, "--preset", preset, manifest.preset.name)
        agree(manifest, "--interval", interval, manifest.interval)
        how, chosen, interval = manifest.semantics, manifest.preset, manifest.interval
        sc = replay_scenario(manifest, city=city, scenario=scenario, seed=seed, horizon=horizon)
        console.print(
            escape(
                f"replaying {objective} as its run did ({manifest.origin}): {sc.city.name} "
                f"{sc.label}, {how} semantics, preset {chosen.name}, decisions every "
                f"{interval} s"
            ),
            soft_wrap=True,
        )
    seed = seed or 0
    two_level = {
        "objective": objective,
        "backend": backend,
        "level1": level1,
        "preset": chosen,
        "fallbacks": fallback_policy(objective),
    }
    run = (sc, method, how, interval, seed, model, proposer)
    searching = {
        "sets": set_task(sets, budget, sc, city=city, shape=scenario or "S2", horizon=horizon),
        "save_policy": save_policy,
        "where": (city or sc.city.name, scenario or "S2"),
        "policy": policy,
    }
    compact = compact_run(len(sc.requests), records is not None)
    with sim_progress(err):  # a long run shows its progress on stderr
        result, extra = _simulate_once(
            *run, tie_seed, two_level, check, searching, reposition=reposition, compact=compact
        )
    summary = dict(result.metrics)
    summary.update(extra)
    if reposition != "none":
        summary["reposition"] = reposition
    if scenario_seed is not None:
        summary["scenario_seed"] = scenario_seed
    summary["peak_rss_mb"] = peak_rss_mb()  # the whole process, so far (a machine fact)
    print_result(summary)
    if manifest is not None and tie_seed is None:
        _compare_with_run(manifest, float(result.total_wait_s))
    if ties > 0:
        with sim_progress(err):
            waits = [
                _simulate_once(*run, k, two_level, check, reposition=reposition, compact=compact)[
                    0
                ].mean_wait_min
                for k in range(ties)
            ]
        spread = tie_spread(waits)
        summary["ties"] = spread
        console.print(
            f"over {ties} tie seeds: mean {spread['mean']:.2f} min, sd {spread['sd']:.2f}, "
            f"min {spread['min']:.2f}, max {spread['max']:.2f}"
        )
    if json_out:
        write_json_file(json_out, {**summary, "provenance": provenance()})
        console.print(escape(f"summary written to {json_out}"))
    if records:
        result.write_records_csv(records)
        console.print(escape(f"records written to {records}"))


def _is_policy_run(objective: str) -> bool:
    """`--objective RUN_DIR`: an evolution's run directory, whose policy applies anywhere."""
    return Path(objective).is_dir() and RunLayout(Path(objective)).has_config()


def _precheck_objective_file(spec: str) -> None:
    """An empty or code-less `--objective FILE` is said in words for the person, not the LLM."""
    path = Path(spec)
    if spec in MANUAL_OBJECTIVE_NAMES or spec == "-" or not path.is_file():
        return
    from modevolve.objective_code import ObjectiveCodeError, parse_answer

    text = read_text(path)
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


def _precheck_reposition_file(spec: str) -> None:
    """`--reposition FILE`: the file must hold a repositioning objective that passes the
    checker; a refusal is the checker's one-line verdict."""
    path = Path(spec)
    if not path.is_file():
        raise ModevolveError(
            f"--reposition must be one of {', '.join(REPOSITIONS)} or a file of repositioning "
            f"objective code, got {spec!r}"
        )
    from modevolve.reposition.objective import check_reposition

    verdict = check_reposition(read_text(path))
    if not verdict.ok:
        raise ModevolveError(f"--reposition {spec}: {verdict.message}")


def fallback_policy(objective: str) -> str:
    """What level 1 does when the user's objective fails at a step (`two_level.FALLBACK_POLICIES`):
    a manual objective never fails; a file's refusal is an error; a steps folder's too, at a step
    whose every solve failed (its run may have fallen back in some rounds of a step, as the
    replay then does)."""
    if objective in MANUAL_OBJECTIVE_NAMES:
        return "default"
    return "error_whole_step" if Path(objective).is_dir() else "error"


def _manifest_of(objective: str) -> ReplayManifest | None:
    """The replay manifest of a steps folder given as `--objective` (None: not one, or none)."""
    if objective in MANUAL_OBJECTIVE_NAMES or not Path(objective).is_dir():
        return None
    return read_manifest(objective)


def replay_scenario(
    manifest: ReplayManifest,
    *,
    city: str | None,
    scenario: str | None,
    seed: int | None,
    horizon: int | None,
) -> Any:
    """The scenario a steps folder was evolved on: rebuilt from its manifest, or from the options
    given, which must then give that very scenario (the same fingerprint)."""
    from modevolve.evolve.run import scenario_fingerprint

    given = [
        f"{flag} {value}"
        for flag, value in (
            ("--city", city),
            ("--scenario", scenario),
            ("--seed", seed),
            ("--horizon", horizon),
        )
        if value is not None
    ]
    spec = scenario if scenario is not None else manifest.scenario_spec
    if spec is None or (scenario is None and _is_missing_folder(spec)):
        where = f" (its instance folder {spec} is not there)" if spec else ""
        raise ModevolveError(
            f"{manifest.origin}: the steps were evolved on {manifest.describe_scenario()}, which "
            f"cannot be rebuilt here{where}; pass --scenario with that instance folder"
        )
    seed_used = seed if seed is not None else (manifest.seed or 0)
    sc = resolve_city_scenario(
        city if city is not None else manifest.city, spec, seed=seed_used, horizon=horizon
    )
    found = scenario_fingerprint(sc)
    if found != manifest.scenario_hash and not given:
        raise ModevolveError(
            f"{manifest.origin}: the steps were evolved on {manifest.describe_scenario()}, which "
            f"cannot be rebuilt here ({spec} gives fingerprint {found}); pass --scenario with "
            "that instance folder"
        )
    if found != manifest.scenario_hash:
        options = " ".join(given)
        raise ModevolveError(
            f"{options} contradicts the steps folder: it gives {sc.city.name} {sc.label} "
            f"(fingerprint {found}), but the steps were evolved on "
            f"{manifest.describe_scenario()} ({manifest.origin}); drop those options to replay "
            "it exactly, or pass a single step file to apply that objective elsewhere"
        )
    return sc


def _is_missing_folder(spec: str) -> bool:
    return ("/" in spec or "\\" in spec) and not Path(spec).is_dir()


def _compare_with_run(manifest: ReplayManifest, total_wait_s: float) -> None:
    """Say so when a replay's total wait is not its run's recorded best fitness."""
    if manifest.best_fitness is not None and total_wait_s != manifest.best_fitness:
        console.print(
            escape(
                f"note: this replay's total wait {total_wait_s:.0f} s differs from the best "
                f"fitness its run recorded, {manifest.best_fitness:.0f} s ({manifest.origin})"
            ),
            soft_wrap=True,
        )


def _simulate_once(
    sc: Any,
    method: str,
    semantics: Semantics,
    interval: int | None,
    seed: int,
    model: str | None,
    proposer: str,
    tie_seed: int | None,
    two_level: dict[str, Any],
    check: bool,
    searching: dict[str, Any] | None = None,
    *,
    reposition: str = "none",
    compact: bool = False,
) -> tuple[Any, dict[str, Any]]:
    """One run of `method`; FunSearch/EoH search first and say so (their wall_s includes it).
    `compact`: the final simulation keeps its records as arrays (`compact_run`)."""

    extra: dict[str, Any] = {}
    searching = searching or {}
    policy = searching.get("policy")
    if policy is not None:
        with compact_records(compact):
            result = simulate(sc, policy.planner(), semantics=semantics, interval=interval)
        extra = {"policy": str(two_level["objective"]), "policy_method": policy.method}
    elif REGISTRY[method].searches:
        t0 = time.perf_counter()
        task = searching.get("sets")
        options = {} if task is None else {"sets": task}
        searched = search_planner(
            method, scenario=sc, seed=seed, proposer=proposer, semantics=semantics, **options
        )
        search_s = time.perf_counter() - t0
        found = searched.found
        where = "on this scenario" if task is None else "over the training instances"
        console.print(
            escape(
                f"{method}: searched {len(found.samples)} programs with {found.proposer} "
                f"in {search_s:.1f} s (best {found.best_fitness:.2f} min {where}); "
                "simulating the best"
            )
        )
        if task is not None:
            print_sets(found)  # type: ignore[arg-type]
        if searching.get("save_policy") is not None:
            city_name, shape = searching["where"]
            write_policy(
                searching["save_policy"],
                found,  # type: ignore[arg-type]
                method=method,
                semantics=semantics,
                interval=SimSettings(semantics, interval).step_s,
                city=city_name,
                shape=shape,
                seed=seed,
            )
        request = PlannerRequest(sc, semantics=semantics, reposition=reposition)
        planner = with_reposition(searched.planner, request)
        with compact_records(compact):
            result = simulate(sc, planner, semantics=semantics, interval=interval)
        extra = {
            "search_wall_s": search_s,
            "wall_s": result.metrics["wall_s"] + search_s,
            **set_extra(found),
        }
    else:
        opts = {**two_level, "tie_seed": tie_seed} if method == "two-level" else {}
        # another method may learn from the records of simulations of its own (full-rl)
        with compact_records(compact and method == "two-level"):
            result = run_method(
                sc,
                method,
                semantics=semantics,
                interval=interval,
                seed=seed,
                model=model,
                reposition=reposition,
                **opts,
            )
    if check:
        problems = check_invariants(result)
        if problems:
            raise ModevolveError(f"invariant violated: {problems[0]} (+{len(problems) - 1})")
    return result, extra


def compact_run(n_requests: int, records: bool) -> bool:
    """Whether the run keeps its records as arrays, without the event log
    (`modevolve.sim.records`): with `--records`, or from `COMPACT_MIN_REQUESTS` requests on.
    The summary and the records file are the same either way."""
    return records or n_requests >= COMPACT_MIN_REQUESTS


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
        (
            "decision p50 / p99 / max (ms)",
            " / ".join(
                f"{1000 * m.get(f'decision_{q}_s', 0.0):.0f}" for q in ("p50", "p99", "max")
            ),
        ),
        ("wall (s)", f"{m['wall_s']:.3f}"),
    ]
    if "search_wall_s" in m:
        rows.append(("of which search (s)", f"{m['search_wall_s']:.3f}"))
    if "reposition" in m:
        rows.append(("repositioning moves", str(m["reposition_moves"])))
        rows.append(("empty driving per served (s)", f"{m['empty_per_served_s']:.0f}"))
    for k, v in rows:
        table.add_row(k, v)
    console.print(table)
