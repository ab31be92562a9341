"""The full method: harmony search over prompts, evaluated by simulation (Sec. 3.3, App. Alg.).

Generation 0 is N individuals of W1 at every step; each later generation makes N new individuals
(Alg. "Generate New Individual"), evaluates them in parallel, merges them with the old population
and keeps the best N. Every finished individual is written to the run directory at once, so a
killed run loses at most the individuals in flight; `resume=True` reloads them and repeats the
same seeded decisions (LLM answers come back from the cache, never paid twice).
"""

from __future__ import annotations

import hashlib
import json
import logging
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modevolve.dispatch.code_objective import FALLBACK_MARKER
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.replay_manifest import ReplayManifest, scenario_spec
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import ModevolveError, RunStopped
from modevolve.evolve.evaluate import Task, evaluate, evaluate_instance, merge_runs
from modevolve.evolve.executor import Executor, LocalExecutor, map_keeping
from modevolve.evolve.harmony import plan_individual, ranked, rng_for, survivors
from modevolve.evolve.heldout import HeldOut, budget_settings, generation_sizes
from modevolve.evolve.individual import NO_ANSWER, Individual
from modevolve.evolve.policy import write_policy
from modevolve.evolve.reposition_gene import EVOLVE_REPOSITIONS, reposition_gene
from modevolve.evolve.rundir import RunConfig, RunDir, RunSummary
from modevolve.evolve.settings import EvolveSettings
from modevolve.instance_sets import VALIDATE_TOP, TrainingInstance, held_out_summary
from modevolve.proposers import OFFLINE_LABEL, ObjectiveProposer
from modevolve.proposers.base import concurrency_of
from modevolve.provenance import provenance
from modevolve.reposition import RepositioningPlanner, forecast_for, get_policy
from modevolve.scenarios import Scenario, save_instance
from modevolve.sim import SimSettings, n_decisions, simulate

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EvolveResult:
    """The outcome of an evolution (also written as `summary.json` in the run directory)."""

    run_dir: Path
    best: Individual
    population: tuple[Individual, ...]
    history: tuple[dict[str, Any], ...]
    summary: RunSummary


def map_on_set(
    executor: Executor,
    scenarios: Sequence[Scenario],
    instances: Sequence[TrainingInstance],
    tasks: Sequence[Task],
    proposer: ObjectiveProposer,
    settings: EvolveSettings,
    keep: Callable[[int, Individual], None],
) -> None:
    """Every task on every instance of a set, one executor item per (task, instance), so that
    the workers share a generation's simulations evenly whatever each candidate costs;
    `keep(i, individual)` once task i's instances are all in (`merge_runs`, in the set's order,
    so the serial result). On Ctrl-C a task with an instance left is not kept."""
    n = len(instances)
    items = [
        (scenarios[k], instances[k], task, proposer, settings) for task in tasks for k in range(n)
    ]
    parts: dict[int, dict[int, Individual]] = {}

    def keep_part(j: int, ind: Individual) -> None:
        i, k = divmod(j, n)
        got = parts.setdefault(i, {})
        got[k] = ind
        if len(got) == n:
            keep(i, merge_runs([got[m] for m in range(n)]))

    map_keeping(executor, evaluate_instance, items, keep_part)


def scenario_fingerprint(scenario: Scenario) -> str:
    """A hash of what the simulation sees: requests, vehicles, horizon and travel times."""
    tt = scenario.city.travel_time
    doc = {
        "zones": list(scenario.city.zone_ids),
        "travel_time": [list(tt.shape), str(tt.dtype), hashlib.sha256(tt.tobytes()).hexdigest()],
        "requests": [[r.id, r.origin, r.destination, r.time] for r in scenario.requests],
        "vehicles": [[v.id, v.start, v.available] for v in scenario.vehicles],
        "horizon": scenario.horizon,
    }
    text = json.dumps(doc, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


#: Settings that do not change a run's results (a resume may change them).
_FREE_SETTINGS = ("workers",)


def _differences(old: dict[str, Any], new: RunConfig) -> list[str]:
    """What differs between a run directory's config and the run asked for, in words."""
    diffs = []
    old_city, new_city = old.get("scenario", {}).get("city"), new["scenario"]["city"]
    if old_city is not None and old_city != new_city:
        diffs.append(f"city {old_city!r} there, {new_city!r} here")
    old_hash = old.get("scenario_hash")
    if old_hash is not None and old_hash != new["scenario_hash"]:
        names = (old.get("scenario", {}).get("name"), new["scenario"]["name"])
        diffs.append(
            f"scenario {names[0]!r} there, {names[1]!r} here (different contents)"
            if names[0] != names[1]
            else f"scenario {names[0]!r} has different contents"
        )
    if "proposer" in old and old["proposer"] != new["proposer"]:
        diffs.append(f"proposer {old['proposer']!r} there, {new['proposer']!r} here")
    for key in ("shape", "sets", "budget"):  # instance sets and budget (absent: none)
        if old.get(key) != new.get(key):
            diffs.append(f"{key} {old.get(key)!r} there, {new.get(key)!r} here")
    old_s, new_s = old.get("settings", {}), new["settings"]
    for key in sorted(set(old_s) | set(new_s)):
        was = old_s.get(key, "paper" if key == "preset" else None)  # runs before presets
        if key not in _FREE_SETTINGS and was != new_s.get(key):
            diffs.append(f"{key} {was!r} there, {new_s.get(key)!r} here")
    return diffs


def _check_config(rd: RunDir, config: RunConfig, resume: bool) -> float:
    """Check that `rd` may hold this run; returns the wall time already spent in it."""
    run_dir, cfg = rd.root, rd.config_file
    spent = 0.0
    if cfg.exists():
        if not resume:
            raise ModevolveError(f"{run_dir} already holds a run; pass --resume or another dir")
        try:
            old = rd.read_config()
        except (OSError, ValueError) as e:
            raise ModevolveError(f"{cfg}: unreadable ({e}); cannot resume this run") from None
        diffs = _differences(dict(old), config)
        if diffs:
            raise ModevolveError(
                f"{run_dir} holds a different run, cannot resume it: {'; '.join(diffs)}; "
                "pass the same options as that run, or another --run-dir"
            )
        spent = rd.read_spent()
    elif resume:
        raise ModevolveError(f"{run_dir}: nothing to resume (no {RunDir.config_file})")
    rd.write_config(config)
    return spent


def evolve(
    scenario: Scenario,
    proposer: ObjectiveProposer,
    settings: EvolveSettings | None = None,
    run_dir: str | Path = "runs/evolve",
    *,
    resume: bool = False,
    executor: Executor | None = None,
    meta: dict[str, Any] | None = None,
    on_event: Callable[[dict[str, Any]], None] | None = None,
    held_out: HeldOut | None = None,
    budget: int | None = None,
    reposition: str = "none",
) -> EvolveResult:
    """Evolve level-1 objectives for `scenario` with `proposer`; write everything to `run_dir`.

    `held_out` (`evolve.heldout`): the fitness is the mean over its training instances
    (`scenario` is then its first), the validation set picks the returned policy and the test set
    scores it. `budget`: at most that many simulations of one training instance
    (`heldout.generation_sizes`).

    `resume=True` continues the run in `run_dir`, which must be the same run (city, scenario
    contents, proposer and settings; else a ModevolveError names what differs). `on_event` gets
    dicts by `kind`: `generation` (one starts; `todo` of `size` to evaluate), `loaded` (an
    individual finished before the resume), `individual` (one just evaluated),
    `generation_done` (its convergence row) and, with `held_out`, `held_out` (the validation
    and test runs start). `reposition="evolved"` gives every individual a repositioning
    objective too, evolved beside the assignment objectives (`evolve.reposition_gene`,
    docs/repositioning.md).
    """
    if reposition not in EVOLVE_REPOSITIONS:
        raise ModevolveError(
            f"--reposition must be one of {', '.join(EVOLVE_REPOSITIONS)}, got {reposition!r}"
        )
    rd = RunDir(Path(run_dir))
    with rd.lock():
        return _evolve(
            scenario,
            proposer,
            settings or EvolveSettings(),
            rd,
            resume,
            executor,
            meta,
            on_event,
            held_out,
            budget,
            reposition == "evolved",
        )


def _evolve(
    scenario: Scenario,
    proposer: ObjectiveProposer,
    settings: EvolveSettings,
    rd: RunDir,
    resume: bool,
    executor: Executor | None,
    meta: dict[str, Any] | None,
    on_event: Callable[[dict[str, Any]], None] | None,
    held_out: HeldOut | None = None,
    budget: int | None = None,
    repositions: bool = False,
) -> EvolveResult:
    """`evolve` with the run directory locked."""
    t_start = time.perf_counter()
    if held_out is not None:
        scenario = held_out.train[0]
    k = len(held_out.train) if held_out is not None else 1
    settings = budget_settings(settings, budget, k)
    sizes = generation_sizes(settings, budget, k)
    config: RunConfig = {
        "settings": settings.model_dump(),
        "scenario": scenario.summary(),
        "scenario_hash": scenario_fingerprint(scenario),
        "proposer": getattr(proposer, "label", type(proposer).__name__),
        "meta": meta or {},
        "provenance": provenance(),
    }
    if repositions:  # only then: a run without repositioning keeps its config as it was
        config["reposition"] = "evolved"
    if held_out is not None:
        config["shape"] = held_out.shape
        config["sets"] = held_out.sets.to_dict()
    if budget is not None:
        config["budget"] = budget
    spent = _check_config(rd, config, resume)
    t_start -= spent  # a resumed run's wall time counts every session
    if not rd.has_scenario():
        save_instance(scenario, rd.scenario_dir)
    sim = SimSettings(settings.semantics, settings.interval)
    n_steps = n_decisions(scenario, sim)
    n = settings.population
    own_executor = executor is None
    if executor is None:
        executor = LocalExecutor(concurrency_of(proposer), settings.workers)
    emit = on_event or (lambda event: None)
    population: list[Individual] = []
    history: list[dict[str, Any]] = []
    evaluated: list[Individual] = []
    tasks_by_id: dict[int, Task] = {}
    try:
        for gen, size in enumerate(sizes):
            tasks = []
            for slot in range(size):
                ind_id = gen * n + slot
                if gen == 0:
                    plan = plan_individual([], n_steps, hmcr=0.0, par=0.0, rng=rng_for(0))
                else:
                    plan = plan_individual(
                        population,
                        n_steps,
                        hmcr=settings.hmcr,
                        par=settings.par,
                        rng=rng_for(settings.seed, gen, slot),
                        par_selects=settings.par_selects,
                        selection=settings.selection,
                    )
                parents = {
                    p.id: p.slim() for p in population if any(s.parent == p.id for s in plan)
                }
                gene = reposition_gene(population, gen, slot, settings) if repositions else None
                tasks.append(Task(ind_id, gen, plan, parents, gene))
                tasks_by_id[ind_id] = tasks[-1]
            new: list[Individual | None] = [None] * size
            todo = []
            for slot, task in enumerate(tasks):
                done = rd.read_individual(task.individual)
                if done is not None:
                    new[slot] = done
                else:
                    todo.append(slot)
            emit({"kind": "generation", "generation": gen, "todo": len(todo), "size": size})
            for ind in new:
                if ind is not None:
                    emit({"kind": "loaded", "generation": gen, "individual": ind})

            def keep(
                k: int,
                ind: Individual,
                new: list[Individual | None] = new,
                todo: list[int] = todo,
                gen: int = gen,
            ) -> None:
                rd.write_individual(ind)
                rd.write_progress(time.perf_counter() - t_start)
                new[todo[k]] = ind
                evaluated.append(ind)
                emit({"kind": "individual", "generation": gen, "individual": ind})

            if held_out is None:  # Ctrl-C: the finished are kept
                items = [(scenario, tasks[s], proposer, settings) for s in todo]
                map_keeping(executor, evaluate, items, keep)
            else:
                train, todo_tasks = held_out.training(), [tasks[s] for s in todo]
                map_on_set(executor, held_out.train, train, todo_tasks, proposer, settings, keep)
            finished = [ind for ind in new if ind is not None]
            population = survivors(population, finished, n)
            row = _generation_row(gen, population, finished)
            history.append(row)
            rd.write_generation(gen, {**row, "population": [_brief(p) for p in population]})
            emit({"kind": "generation_done", **row})
        all_inds = [
            ind
            for gen, size in enumerate(sizes)
            for slot in range(size)
            if (ind := rd.read_individual(gen * n + slot)) is not None
        ]
        best = ranked(population)[0]
        scores = None
        if held_out is not None:
            emit({"kind": "held_out", "candidates": min(VALIDATE_TOP, len(all_inds))})
            scores = score_held_out(held_out, all_inds, tasks_by_id, proposer, settings, executor)
            best = scores.chosen
    except RunStopped as e:
        if e.kind == "endpoint_down":
            _drop_unanswered(rd, evaluated)
        raise
    finally:
        if own_executor:
            executor.close()
    run = _Finished(best, tasks_by_id[best.id], all_inds, history, scores, held_out, budget)
    summary = _finish(rd, scenario, settings, run, t_start, config)
    return EvolveResult(rd.root, best, tuple(population), tuple(history), summary)


@dataclass(frozen=True)
class HeldOutScores:
    """What the validation and test sets said: the returned individual (`chosen`), each
    validated candidate with its run on the validation instances, and the chosen one's runs on
    the validation and test instances (None: that set is empty)."""

    chosen: Individual
    validated: tuple[tuple[Individual, Individual], ...]
    validation: Individual | None
    test: Individual | None

    @property
    def simulations(self) -> tuple[int, int]:
        """Simulations spent on validation and on the test set."""
        val = sum(len(run.instances) for _, run in self.validated)
        return val, len(self.test.instances) if self.test is not None else 0


def score_held_out(
    held_out: HeldOut,
    candidates: list[Individual],
    tasks: Mapping[int, Task],
    proposer: ObjectiveProposer,
    settings: EvolveSettings,
    executor: Executor,
) -> HeldOutScores:
    """Pick the returned individual (`evolve.heldout`: by validation among the `VALIDATE_TOP`
    best training candidates, else the best training fitness) and score it on the test set."""
    valid = [c for c in ranked(candidates) if c.fitness is not None]
    chosen = ranked(candidates)[0]
    validated: list[tuple[Individual, Individual]] = []
    validation = None
    if held_out.validate and valid:
        top = valid[:VALIDATE_TOP]
        sets = held_out.sets
        runs = _run_on(held_out.validate, sets.validate, top, tasks, proposer, settings, executor)
        validated = list(zip(top, runs, strict=True))
        order = sorted(range(len(top)), key=lambda i: (_or_inf(runs[i].mean_wait_min), i))
        chosen, validation = top[order[0]], runs[order[0]]
    test = None
    if held_out.test:
        seeds = held_out.sets.test
        test = _run_on(held_out.test, seeds, [chosen], tasks, proposer, settings, executor)[0]
    return HeldOutScores(chosen, tuple(validated), validation, test)


def _or_inf(x: float | None) -> float:
    return float("inf") if x is None else x


def _run_on(
    scenarios: tuple[Scenario, ...],
    seeds: tuple[int, ...],
    individuals: list[Individual],
    tasks: Mapping[int, Task],
    proposer: ObjectiveProposer,
    settings: EvolveSettings,
    executor: Executor,
) -> list[Individual]:
    """Each individual's policy run on every instance of a held-out set, in order."""
    instances = tuple(TrainingInstance(s) for s in seeds)
    out: list[Individual | None] = [None] * len(individuals)

    def keep(i: int, ind: Individual) -> None:
        out[i] = ind

    todo = [tasks[ind.id] for ind in individuals]
    map_on_set(executor, scenarios, instances, todo, proposer, settings, keep)
    return [ind for ind in out if ind is not None]


def _unanswered(ind: Individual) -> bool:
    """Every query of `ind` got no answer from the endpoint (no connection, an HTTP error, a
    malformed reply: its fitness says nothing)."""
    queried = [s for s in ind.steps if s.queried]
    return bool(queried) and all(not s.ok and s.error_kind == NO_ANSWER for s in queried)


def _drop_unanswered(rd: RunDir, evaluated: list[Individual]) -> None:
    """When the endpoint is lost, forget this session's last individuals that got no answer at
    all, so that a resume asks for them again instead of keeping default-objective stand-ins."""
    for ind in reversed(evaluated):
        if not _unanswered(ind):
            break
        rd.forget_individual(ind.id)
        log.info("forgetting individual %d (the endpoint never answered it)", ind.id)


def _brief(ind: Individual) -> dict[str, Any]:
    return {
        "id": ind.id,
        "generation": ind.generation,
        "fitness": ind.fitness,
        "mean_wait_min": ind.mean_wait_min,
        "operators": [s.operator for s in ind.steps],
        "errors": ind.n_errors,
        "error": ind.error,
    }


def _generation_row(
    gen: int, population: list[Individual], new: list[Individual]
) -> dict[str, Any]:
    fits = [p.fitness for p in population if p.fitness is not None]
    queries = sum(i.n_queries for i in new)
    return {
        "generation": gen,
        "best_fitness": min(fits) if fits else None,
        "mean_fitness": sum(fits) / len(fits) if fits else None,
        "best_mean_wait_min": ranked(population)[0].mean_wait_min if population else None,
        "new_best_fitness": min((i.fitness for i in new if i.fitness is not None), default=None),
        "queries": queries,
        "errors": sum(i.n_errors for i in new),
        "tokens": sum(i.tokens for i in new),
    }


def write_best(run_dir: Path, best: Individual) -> Path:
    """The best individual's objectives: `best/objective.txt` (its first valid objective) and one
    file per step (`best/steps/step_000.txt`, ...) that `simulate --objective` replays exactly."""
    return RunDir(run_dir).write_best(best)


@dataclass(frozen=True)
class _Finished:
    """A search's outcome as `_finish` writes it: the returned individual and its task, every
    individual evaluated, the convergence rows, the held-out scores and the budget."""

    best: Individual
    task: Task
    inds: list[Individual]
    history: list[dict[str, Any]]
    scores: HeldOutScores | None
    held_out: HeldOut | None
    budget: int | None


def _references(scenarios: tuple[Scenario, ...], settings: EvolveSettings) -> dict[str, float]:
    """The manual objectives' mean wait (min), averaged over `scenarios`."""
    refs = {}
    for name in ("default", "first-job-wait"):
        waits = [
            simulate(
                sc,
                TwoLevelDispatcher(manual_objective(name)),
                settings.semantics,
                settings.interval,
            ).mean_wait_min
            for sc in scenarios
        ]
        refs[name] = statistics.fmean(waits)
    return refs


def _finish(
    rd: RunDir,
    scenario: Scenario,
    settings: EvolveSettings,
    run: _Finished,
    t_start: float,
    config: RunConfig,
) -> RunSummary:
    best, inds, scores = run.best, run.inds, run.scores
    best_file = rd.write_best(best, replay_manifest(rd, scenario, settings, best, config))
    write_policy(rd, run.task)
    rd.write_convergence(run.history)
    held_out = run.held_out
    refs = _references(held_out.train if held_out is not None else (scenario,), settings)
    if best.reposition is not None:
        lp = RepositioningPlanner(
            TwoLevelDispatcher(manual_objective("first-job-wait")),
            get_policy("lp"),
            forecast_for(scenario),
        )
        res = simulate(scenario, lp, settings.semantics, settings.interval)
        refs["first-job-wait+lp"] = res.mean_wait_min
    queries = sum(i.n_queries for i in inds)
    errors = sum(i.n_errors for i in inds)
    kinds: dict[str, int] = {}
    for i in inds:
        for s in i.steps:
            if s.queried and not s.ok:
                kinds[s.error_kind or "unknown"] = kinds.get(s.error_kind or "unknown", 0) + 1
    search_calls = sum(i.llm_calls(OFFLINE_LABEL) for i in inds)
    evaluations = sum(len(i.instances) or 1 for i in inds)
    summary: RunSummary = {
        "scenario": scenario.label,
        "city": scenario.city.name,
        "proposer": config["proposer"],
        "best_individual": best.id,
        "best_fitness": best.fitness,
        "best_mean_wait_min": best.mean_wait_min,
        "default_mean_wait_min": refs["default"],
        "first_job_wait_mean_wait_min": refs["first-job-wait"],
        "best_objective_file": str(best_file),
        "best_steps_dir": str(rd.best_steps_dir),
        "evaluations": evaluations,
        "llm_calls": search_calls,
        "queries": queries,
        "cached_queries": sum(i.n_cached for i in inds),
        "tokens": sum(i.tokens for i in inds),
        "error_rate": errors / queries if queries else 0.0,
        "errors_by_kind": kinds,
        "failed_runs": sum(1 for i in inds if i.fitness is None),
        "wall_s": time.perf_counter() - t_start,
        "scenario_hash": config["scenario_hash"],
        "settings": settings.model_dump(),
        "provenance": provenance(),
    }
    if best.reposition is not None:
        summary["reposition"] = "evolved"
        summary["first_job_wait_lp_mean_wait_min"] = refs["first-job-wait+lp"]
        summary["best_reposition_file"] = str(rd.best_reposition_file)
    if held_out is not None or run.budget is not None:
        extra = _held_out_keys(best, held_out, scores, evaluations, search_calls, settings)
        summary.update(extra)  # type: ignore[typeddict-item]
        summary["budget"] = run.budget
        summary["wall_s"] = time.perf_counter() - t_start
    rd.write_summary(summary)
    return summary


def _held_out_keys(
    best: Individual,
    held_out: HeldOut | None,
    scores: HeldOutScores | None,
    evaluations: int,
    search_calls: int,
    settings: EvolveSettings,
) -> dict[str, Any]:
    """The summary's `instance_sets.HELD_OUT_KEYS` and how the sets selected and scored."""
    train = [i.mean_wait_min for i in best.instances] or [best.mean_wait_min]
    if held_out is None or scores is None:
        return held_out_summary(train=train, evaluations=evaluations, llm_calls=search_calls)
    validation = scores.validation
    validate = [i.mean_wait_min for i in validation.instances] if validation else []
    val_calls = sum(run.llm_calls(OFFLINE_LABEL) for _, run in scores.validated)
    test = scores.test
    tests = {i.scenario_seed: i.mean_wait_min for i in test.instances} if test else {}
    val_sims, test_sims = scores.simulations
    out = held_out_summary(
        train=train,
        validate=validate,
        test=tests,
        evaluations=evaluations,
        llm_calls=search_calls + val_calls,
    )
    out["sets"] = held_out.sets.to_dict()
    out["validated"] = [
        {
            "individual": cand.id,
            "train_mean_wait_min": cand.mean_wait_min,
            "validate_mean_wait_min": run.mean_wait_min,
        }
        for cand, run in scores.validated
    ]
    out["validation_simulations"] = val_sims
    out["test_simulations"] = test_sims
    out["test_llm_calls"] = test.llm_calls(OFFLINE_LABEL) if test is not None else 0
    if held_out.test:
        out["test_references"] = _references(held_out.test, settings)
    return out


def replay_manifest(
    rd: RunDir, scenario: Scenario, settings: EvolveSettings, best: Individual, config: RunConfig
) -> ReplayManifest:
    """What `best/steps/` needs to be replayed exactly anywhere (`dispatch.replay_manifest`);
    with instance sets the steps and the fitness are those of the first training instance."""
    first = best.instances[0] if best.instances else None
    return ReplayManifest(
        semantics=settings.semantics,
        preset=settings.preset_spec,
        interval=SimSettings(settings.semantics, settings.interval).step_s,
        query_interval=settings.query_interval,
        loop=settings.loop,
        city=scenario.city.source.removeprefix("builtin:"),
        scenario=scenario.label,
        scenario_spec=scenario_spec(scenario.label, scenario.source, rd.scenario_dir),
        seed=scenario.seed,
        horizon=scenario.horizon,
        scenario_hash=config["scenario_hash"],
        best_fitness=first.fitness if first is not None else best.fitness,
        best_mean_wait_min=first.mean_wait_min if first is not None else best.mean_wait_min,
    )


def replay_best(run_dir: str | Path, scenario: Scenario, settings: EvolveSettings) -> float:
    """Re-simulate the best individual from its step files; returns its total wait (seconds)."""
    steps = RunDir(Path(run_dir)).best_objective()
    planner = TwoLevelDispatcher(steps, level1_mode=settings.preset_spec.level1_mode)
    res = simulate(scenario, planner, settings.semantics, settings.interval)
    return float(res.total_wait_s)


__all__ = [
    "FALLBACK_MARKER",
    "EvolveResult",
    "evolve",
    "replay_best",
    "scenario_fingerprint",
    "write_best",
]
