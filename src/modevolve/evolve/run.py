"""The full method: harmony search over prompts, evaluated by simulation (Sec. 3.3, App. Alg.).

Generation 0 is N individuals of W1 at every step; each later generation makes N new individuals
(Alg. "Generate New Individual"), evaluates them in parallel, merges them with the old population
and keeps the best N. Every finished individual is written to the run directory at once, so a
killed run loses at most the individuals in flight; `resume=True` reloads them and repeats the
same seeded decisions (LLM answers come back from the cache, never paid twice).
"""

from __future__ import annotations

import csv
import json
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modevolve.dispatch.code_objective import FALLBACK_MARKER, StepwiseObjective
from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import ModevolveError
from modevolve.evolve.evaluate import Task, evaluate
from modevolve.evolve.executor import Executor, LocalExecutor
from modevolve.evolve.harmony import plan_individual, ranked, rng_for, survivors
from modevolve.evolve.individual import Individual, write_json_atomic
from modevolve.evolve.settings import EvolveSettings
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
from modevolve.proposers import OFFLINE_LABEL, Proposer
from modevolve.scenarios import Scenario, save_instance
from modevolve.sim import SimSettings, decision_times, simulate

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EvolveResult:
    """The outcome of an evolution (also written as `summary.json` in the run directory)."""

    run_dir: Path
    best: Individual
    population: tuple[Individual, ...]
    history: tuple[dict[str, Any], ...]
    summary: dict[str, Any]


def _evaluate_task(scenario: Scenario, task: Task, proposer: Proposer, settings: EvolveSettings):
    return evaluate(scenario, task, proposer, settings)


def _ind_path(run_dir: Path, ind_id: int) -> Path:
    return run_dir / "individuals" / f"ind_{ind_id:05d}.json"


def _load_individual(path: Path) -> Individual | None:
    try:
        return Individual.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, TypeError, KeyError):
        log.warning("ignoring unreadable individual file %s (it will be re-evaluated)", path)
        return None


def _check_config(run_dir: Path, config: dict[str, Any], resume: bool) -> None:
    cfg = run_dir / "config.json"
    if cfg.exists():
        if not resume:
            raise ModevolveError(f"{run_dir} already holds a run; pass --resume or another dir")
        old = json.loads(cfg.read_text(encoding="utf-8"))
        if old.get("settings") != config["settings"]:
            raise ModevolveError(f"{run_dir}: settings differ from the run being resumed")
    elif resume:
        raise ModevolveError(f"{run_dir}: nothing to resume (no config.json)")
    write_json_atomic(cfg, config)


def evolve(
    scenario: Scenario,
    proposer: Proposer,
    settings: EvolveSettings | None = None,
    run_dir: str | Path = "runs/evolve",
    *,
    resume: bool = False,
    executor: Executor | None = None,
    meta: dict[str, Any] | None = None,
    on_event: Callable[[dict[str, Any]], None] | None = None,
) -> EvolveResult:
    """Evolve level-1 objectives for `scenario` with `proposer`; write everything to `run_dir`."""
    settings = settings or EvolveSettings()
    run_dir = Path(run_dir)
    t_start = time.perf_counter()
    config = {
        "settings": settings.model_dump(),
        "scenario": scenario.summary(),
        "proposer": getattr(proposer, "label", type(proposer).__name__),
        "meta": meta or {},
    }
    _check_config(run_dir, config, resume)
    if not (run_dir / "scenario" / "passengers.csv").exists():
        save_instance(scenario, run_dir / "scenario")
    sim = SimSettings(settings.semantics, settings.interval)
    n_steps = len(decision_times(scenario, sim))
    n = settings.population
    own_executor = executor is None
    if executor is None:
        kind = "thread" if "no LLM" not in config["proposer"] else "process"
        executor = LocalExecutor(kind, settings.workers)
    emit = on_event or (lambda event: None)
    population: list[Individual] = []
    history: list[dict[str, Any]] = []
    evaluated: list[Individual] = []
    try:
        for gen in range(settings.iterations + 1):
            tasks = []
            for slot in range(n):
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
                tasks.append(Task(ind_id, gen, plan, parents))
            new: list[Individual | None] = [None] * n
            todo = []
            for slot, task in enumerate(tasks):
                path = _ind_path(run_dir, task.individual)
                done = _load_individual(path) if path.exists() else None
                if done is not None:
                    new[slot] = done
                else:
                    todo.append(slot)
            emit({"kind": "generation", "generation": gen, "todo": len(todo), "size": n})
            items = [(scenario, tasks[s], proposer, settings) for s in todo]
            for k, ind in executor.map_unordered(_evaluate_task, items):
                write_json_atomic(_ind_path(run_dir, ind.id), ind.to_dict())
                new[todo[k]] = ind
                evaluated.append(ind)
                emit({"kind": "individual", "generation": gen, "individual": ind})
            finished = [ind for ind in new if ind is not None]
            population = survivors(population, finished, n)
            row = _generation_row(gen, population, finished)
            history.append(row)
            write_json_atomic(
                run_dir / "generations" / f"gen_{gen:03d}.json",
                {**row, "population": [_brief(p) for p in population]},
            )
            emit({"kind": "generation_done", **row})
    finally:
        if own_executor:
            executor.close()
    all_inds = [
        ind
        for gen in range(settings.iterations + 1)
        for slot in range(n)
        if (ind := _load_individual(_ind_path(run_dir, gen * n + slot))) is not None
    ]
    best = ranked(population)[0]
    summary = _finish(run_dir, scenario, settings, best, all_inds, history, t_start, config)
    return EvolveResult(run_dir, best, tuple(population), tuple(history), summary)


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


def _generation_row(gen: int, population: list[Individual], new: list[Individual]) -> dict:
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
    out = run_dir / "best"
    steps_dir = out / "steps"
    steps_dir.mkdir(parents=True, exist_ok=True)
    for old in steps_dir.glob("step_*.txt"):
        old.unlink()
    first = None
    for s in best.steps:
        if s.ok and s.objective_code:
            text = s.objective_code
            first = first or text
        else:
            text = f"{FALLBACK_MARKER}\n{DEFAULT_OBJECTIVE_CODE}"
        (steps_dir / f"step_{s.step:03d}.txt").write_text(text + "\n", encoding="utf-8")
    obj = out / "objective.txt"
    obj.write_text((first or DEFAULT_OBJECTIVE_CODE) + "\n", encoding="utf-8")
    write_json_atomic(out / "individual.json", best.to_dict())
    return obj


def _finish(
    run_dir: Path,
    scenario: Scenario,
    settings: EvolveSettings,
    best: Individual,
    inds: list[Individual],
    history: list[dict[str, Any]],
    t_start: float,
    config: dict[str, Any],
) -> dict[str, Any]:
    best_file = write_best(run_dir, best)
    with (run_dir / "convergence.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(history[0]))
        w.writeheader()
        w.writerows(history)
    refs = {}
    for name in ("default", "first-job-wait"):
        res = simulate(
            scenario,
            TwoLevelDispatcher(manual_objective(name)),
            settings.semantics,
            settings.interval,
        )
        refs[name] = res.mean_wait_min
    queries = sum(i.n_queries for i in inds)
    errors = sum(i.n_errors for i in inds)
    kinds: dict[str, int] = {}
    for i in inds:
        for s in i.steps:
            if s.queried and not s.ok:
                kinds[s.error_kind or "unknown"] = kinds.get(s.error_kind or "unknown", 0) + 1
    summary = {
        "scenario": scenario.label,
        "city": scenario.city.name,
        "proposer": config["proposer"],
        "best_individual": best.id,
        "best_fitness": best.fitness,
        "best_mean_wait_min": best.mean_wait_min,
        "default_mean_wait_min": refs["default"],
        "first_job_wait_mean_wait_min": refs["first-job-wait"],
        "best_objective_file": str(best_file),
        "best_steps_dir": str(best_file.parent / "steps"),
        "evaluations": len(inds),
        "llm_calls": sum(
            1
            for i in inds
            for s in i.steps
            if s.queried and not s.cached and s.proposer != OFFLINE_LABEL
        ),
        "queries": queries,
        "cached_queries": sum(1 for i in inds for s in i.steps if s.queried and s.cached),
        "tokens": sum(i.tokens for i in inds),
        "error_rate": errors / queries if queries else 0.0,
        "errors_by_kind": kinds,
        "failed_runs": sum(1 for i in inds if i.fitness is None),
        "wall_s": time.perf_counter() - t_start,
        "settings": settings.model_dump(),
    }
    write_json_atomic(run_dir / "summary.json", summary)
    return summary


def replay_best(run_dir: str | Path, scenario: Scenario, settings: EvolveSettings) -> float:
    """Re-simulate the best individual from its step files; returns its total wait (seconds)."""
    steps = StepwiseObjective(Path(run_dir) / "best" / "steps")
    res = simulate(scenario, TwoLevelDispatcher(steps), settings.semantics, settings.interval)
    return float(res.total_wait_s)


__all__ = ["FALLBACK_MARKER", "EvolveResult", "evolve", "replay_best", "write_best"]
