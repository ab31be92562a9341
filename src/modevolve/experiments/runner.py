"""Run a suite: what is missing is run, what is done is skipped (resumable run by run).

The bench directory's layout is `modevolve.experiments.benchdir.BenchDir`; a run's result is
written there atomically (its JSON last: the "done" marker) and an evolution's run directory is
resumed in place after a kill.

A method runs as its registry entry says (`Method.experiment`: the evolution, the transfer;
otherwise one simulation of its planner through `run_method`, the code path of `modevolve
simulate`). A run's result has `status` ``ok``, ``missing`` (the method is not available, or the
run it depends on has no result: retried on every resume, cheap), or ``error`` (kept; rerun
with `retry_failed=True`). Runs are deterministic, so any executor gives the same `metrics`; only
`timing` differs.
"""

from __future__ import annotations

import csv
import io
import logging
import os
import shutil
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from modevolve.dispatch.presets import get_preset
from modevolve.dispatch.replay_manifest import read_manifest
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.errors import ModevolveError
from modevolve.evolve import EvolveSettings, evolve
from modevolve.evolve.executor import Executor, LocalExecutor, map_keeping
from modevolve.evolve.rundir import SEARCH_KEYS, RunDir
from modevolve.experiments.benchdir import STATUSES, BenchDir
from modevolve.experiments.heldout_runs import policy_simulation, run_heldout_search
from modevolve.experiments.suites import (
    RunSpec,
    SearchBudget,
    Suite,
    get_suite,
    row_label,
    unique_runs,
)
from modevolve.proposers.base import concurrency_of
from modevolve.proposers.factory import make_proposer
from modevolve.provenance import provenance
from modevolve.registry import REGISTRY, Method, MethodUnavailable, method_info, run_method
from modevolve.scenarios import Scenario, resolve_scenario
from modevolve.sim import TIMING_KEYS, PassengerRecord, Semantics, SimResult, simulate

log = logging.getLogger(__name__)

#: The search budget's fields that are evolution settings of the same name.
_BUDGET_SETTINGS = ("population", "iterations", "hmcr", "par", "temperature", "composition", "loop")


class DependencyMissing(ModevolveError):
    """The run this one replays has no successful result."""


@dataclass(frozen=True)
class RunOptions:
    """How runs execute (never part of a run's identity): `inner_workers` parallel evaluations
    inside one evolution (1: serial; the suite's executor already parallelises runs);
    `llm_config` the TOML of an `[llm]` table for ``--proposer llm``."""

    inner_workers: int = 1
    llm_config: str | None = None


@dataclass
class SuiteOutcome:
    """What `run_suite` did: counts per status, the runs it executed and skipped."""

    out_dir: Path
    suite: str
    manifest: Path
    executed: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    status: dict[str, str] = field(default_factory=dict)
    errors: dict[str, str] = field(default_factory=dict)
    wall_s: float = 0.0

    def count(self, status: str) -> int:
        return sum(1 for s in self.status.values() if s == status)

    def reasons(self, status: str) -> dict[str, int]:
        """Why runs have `status` (missing or error): each distinct message and its count."""
        out: dict[str, int] = {}
        for run_id, s in self.status.items():
            if s == status:
                why = self.errors.get(run_id) or "no reason recorded"
                out[why] = out.get(why, 0) + 1
        return out


def load_result(out_dir: Path, run_id: str) -> dict[str, Any] | None:
    """A run's result, or None when absent or unreadable (then it is run again)."""
    return BenchDir(Path(out_dir)).read_result(run_id)


def _needs_run(result: dict[str, Any] | None, retry_failed: bool) -> bool:
    if result is None or result["status"] == "missing":
        return True
    return result["status"] == "error" and retry_failed


# ---------------------------------------------------------------------------------------------
# One run (executes in a worker: a process, a thread, or a Ray task)


def execute_run(spec_data: dict[str, Any], out_dir: str, options: dict[str, Any]) -> dict[str, Any]:
    """Run one spec and return its result (the caller writes it). Never raises for a run's
    own failure: a missing method or any error becomes the result's status."""
    spec = RunSpec.from_dict(spec_data)
    opts = RunOptions(**options)
    info = method_info(spec.method)
    t0 = time.perf_counter()
    result: dict[str, Any] = {
        "run_id": spec.run_id,
        "spec": {k: v for k, v in spec.to_dict().items() if k != "tags"},
        "method": spec.method,
        "label": row_label(spec.row),
        "category": info.category,
        "status": "ok",
        "error": None,
        "provenance": provenance(),
    }
    try:
        result.update(_execute(spec, info, Path(out_dir), opts))
    except (MethodUnavailable, DependencyMissing) as e:
        result.update(status="missing", error=str(e))
    except Exception as e:
        log.warning("run %s failed: %s: %s", spec.run_id, type(e).__name__, e)
        result.update(
            status="error",
            error=f"{type(e).__name__}: {e}",
            traceback=traceback.format_exc(limit=8),
        )
    result.setdefault("timing", {})["run_s"] = time.perf_counter() - t0
    return result


def scenario_of(spec: RunSpec) -> Scenario:
    seed = spec.scenario_seed if spec.scenario_seed is not None else 0
    return resolve_scenario(spec.city, spec.scenario, seed=seed)


def run_planner_method(
    info: Method,
    scenario: Scenario,
    seed: int,
    search: SearchBudget | None,
    semantics: Semantics,
    proposer: str | None = None,
    reposition: str | None = None,
) -> SimResult:
    """One simulation of a planner method through `run_method` (the same code path as
    `modevolve simulate`); a search method gets the run's search budget and proposer, and
    `reposition` composes the planner with that policy (`simulate --reposition`). An
    unregistered method or missing package is `MethodUnavailable`."""
    if info.name not in REGISTRY:
        raise MethodUnavailable(
            f"method {info.name!r} is not one of the registered methods "
            f"(have: {', '.join(REGISTRY)})"
        )
    options: dict[str, Any] = {}
    if info.searches:
        options.update(
            population=search.population if search is not None else None,
            iterations=search.iterations if search is not None else None,
            proposer=proposer or "offline",
        )
    try:
        return run_method(
            scenario,
            info.name,
            semantics=semantics,
            seed=seed,
            reposition=reposition or "none",
            **options,
        )
    except ImportError as e:
        raise MethodUnavailable(f"method {info.name!r} needs a missing package: {e}") from None


def simulation(
    spec: RunSpec, scenario: Scenario, out_dir: Path, opts: RunOptions
) -> tuple[SimResult, dict[str, Any]]:
    """How a method without an experiment of its own runs: one simulation of its planner."""
    info = method_info(spec.method)
    res = run_planner_method(
        info, scenario, spec.run, spec.search, spec.semantics, spec.proposer, spec.reposition
    )
    return res, {}


def _execute(spec: RunSpec, info: Method, out_dir: Path, opts: RunOptions) -> dict[str, Any]:
    if spec.sets is not None:  # a search on instance sets (the heldout suite)
        return run_heldout_search(spec, out_dir, opts.llm_config)
    scenario = scenario_of(spec)
    if spec.source is not None and spec.source.sets is not None:
        run = policy_of_source  # a held-out search's policy on one instance (heldout suite)
    else:
        run = info.run_experiment() or simulation
    if spec.reposition is not None and run not in (simulation, policy_of_source):
        raise ModevolveError(f"run {spec.run_id}: {spec.method} cannot be repositioned here")
    res, extra = run(spec, scenario, out_dir, opts)
    metrics = {k: v for k, v in res.metrics.items() if k not in TIMING_KEYS}
    timing = {k: float(res.metrics[k]) for k in TIMING_KEYS if k in res.metrics}
    timing.update(extra.pop("timing", {}))
    return {
        "scenario": scenario.summary(),
        "metrics": metrics,
        "timing": timing,
        **extra,
        "records_csv": _records_csv(res),
        "events_csv": _events_csv(res),
    }


def policy_of_source(
    spec: RunSpec, scenario: Scenario, out_dir: Path, opts: RunOptions
) -> tuple[SimResult, dict[str, Any]]:
    """The policy a held-out search run (the run's source) returned, applied to this run's
    instance with its repositioning policy (`heldout_runs.policy_simulation`)."""
    assert spec.source is not None
    src = load_result(out_dir, spec.source.run_id)
    if src is None or src["status"] != "ok":
        raise DependencyMissing(f"source run {spec.source.run_id} has no result yet")
    return policy_simulation(spec, scenario, out_dir, opts.llm_config)


def evolution(
    spec: RunSpec, scenario: Scenario, out_dir: Path, opts: RunOptions
) -> tuple[SimResult, dict[str, Any]]:
    """The experiment of an evolving method (`ours`, `ours-best`): harmony search over prompts
    with the method's preset (its `options["preset"]`) and the run's budget, then a replay of
    the best objective."""
    b = spec.search
    if b is None:
        raise ModevolveError(f"run {spec.run_id}: method {spec.method} needs a search budget")
    preset = str(method_info(spec.method).options.get("preset", "paper"))
    settings = EvolveSettings(
        **{k: getattr(b, k) for k in _BUDGET_SETTINGS},
        seed=spec.run,
        semantics=spec.semantics,
        preset=preset,  # type: ignore[arg-type]
    )
    rd = BenchDir(Path(out_dir)).evolve_dir(spec.run_id)
    proposer = make_proposer(
        spec.proposer or "offline",
        seed=spec.run,
        llm_config=opts.llm_config,
        llm_overrides={"temperature": b.temperature},
        cache_dir=rd.llm_cache_dir,
    )
    if opts.inner_workers > 1:
        inner = LocalExecutor(concurrency_of(proposer), opts.inner_workers)
    else:
        inner = LocalExecutor("serial", 1)
    try:
        evo = evolve(
            scenario,
            proposer,
            settings,
            rd.root,
            resume=rd.has_config(),
            executor=inner,
            meta={"bench_run_id": spec.run_id},
        )
    finally:
        inner.close()
    s = evo.summary
    mode = settings.preset_spec.level1_mode
    planner = TwoLevelDispatcher(rd.best_objective(), name=spec.method, level1_mode=mode)
    res = simulate(scenario, planner, spec.semantics)
    conv = rd.read_convergence()
    last = conv[-1] if conv else {}
    search: dict[str, Any] = {k: s.get(k) for k in SEARCH_KEYS}
    queries = float(last.get("queries") or 0)
    search["last_error_rate"] = float(last.get("errors") or 0) / queries if queries else 0.0
    search["replay_matches"] = float(res.total_wait_s) == s["best_fitness"]
    if not search["replay_matches"]:
        log.warning(
            "run %s: replaying the best objective gives %s s of wait, the search recorded %s",
            spec.run_id,
            res.total_wait_s,
            s["best_fitness"],
        )
    extra = {
        "search": search,
        "convergence": conv,
        "evolve_dir": str(rd.root.relative_to(out_dir)),
        "timing": {"search_wall_s": float(s.get("wall_s", 0.0))},
    }
    return res, extra


def transfer(
    spec: RunSpec, scenario: Scenario, out_dir: Path, opts: RunOptions
) -> tuple[SimResult, dict[str, Any]]:
    """The experiment of `transfer`: replay the best objective of the run's source run (an
    evolution) on this run's scenario, with the source's level-1 mode."""
    assert spec.source is not None
    src = load_result(out_dir, spec.source.run_id)
    if src is None or src["status"] != "ok" or "evolve_dir" not in src:
        raise DependencyMissing(f"transfer: source run {spec.source.run_id} has no result yet")
    source_dir = RunDir(out_dir / src["evolve_dir"])
    steps = source_dir.best_objective()
    manifest = read_manifest(source_dir.best_steps_dir)  # the source's preset: its level-1 mode
    mode = manifest.level1_mode if manifest is not None else get_preset("paper").level1_mode
    planner = TwoLevelDispatcher(steps, name=spec.method, level1_mode=mode)
    res = simulate(scenario, planner, spec.semantics)
    n_files = len(steps.by_step)
    return res, {
        "transfer": {
            "source": spec.source.run_id,
            "source_scenario": src.get("scenario", {}).get("name"),
            "source_city": src.get("scenario", {}).get("city"),
            "step_files": n_files,
            "steps_reusing_last_file": max(0, int(res.metrics["n_decisions"]) - n_files),
        }
    }


def _records_csv(res: SimResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = list(PassengerRecord.__dataclass_fields__)
    w.writerow(names)
    for rec in res.records:
        w.writerow([getattr(rec, f) for f in names])
    return buf.getvalue()


def _events_csv(res: SimResult) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["time", "kind", "vehicle", "passenger", "zone"])
    for e in res.events:
        w.writerow([e.time, e.kind, e.vehicle, e.passenger, e.zone])
    return buf.getvalue()


# ---------------------------------------------------------------------------------------------
# The suite


def store_result(out_dir: Path, result: dict[str, Any]) -> Path:
    """Write a run's CSVs, then its JSON (last: its presence means the run is done)."""
    return BenchDir(Path(out_dir)).write_result(result)


def write_manifest(
    out_dir: Path, suite: Suite, specs: Sequence[RunSpec], quick: bool, proposer: str
) -> Path:
    return BenchDir(Path(out_dir)).write_manifest(
        suite.manifest_name(quick),
        {
            "suite": suite.name,
            "version": suite.version,
            "kind": suite.kind,
            "title": suite.title,
            "description": suite.description,
            "quick": quick,
            "quick_note": suite.quick_note if quick else "",
            "proposer": proposer,
            "runs": [s.to_dict() for s in specs],
        },
    )


def _waves(todo: list[RunSpec]) -> Iterator[list[RunSpec]]:
    """Runs whose dependencies are not pending first, then those that depended on them."""
    pending = list(todo)
    while pending:
        ids = {s.run_id for s in pending}
        ready = [s for s in pending if not any(d in ids for d in s.depends_on)]
        if not ready:  # a cycle cannot be built from RunSpec values, but never loop forever
            ready = pending
        yield ready
        pending = [s for s in pending if s not in ready]


def run_suite(
    suite: str | Suite,
    out_dir: str | Path,
    executor: Executor | None = None,
    *,
    quick: bool = False,
    proposer: str = "offline",
    retry_failed: bool = False,
    options: RunOptions | None = None,
    progress: bool = True,
    on_result: Callable[[RunSpec, dict[str, Any]], None] | None = None,
    only: Callable[[RunSpec], bool] | None = None,
    rerun: bool = False,
) -> SuiteOutcome:
    """Run what `suite` still lacks in `out_dir`; skip runs that are done.

    `executor` maps runs over workers (default: one process per core); `on_result` is called
    after each run's result is written; `only` restricts the runs (the manifest still lists
    all; a selected run's source run is run too when it has no result); `rerun` runs the
    selected runs again even when done (an evolution from scratch). A kill loses at most the
    runs in flight; an evolution resumes in its own run dir.
    """
    with BenchDir(Path(out_dir)).lock():
        return _run_suite(
            get_suite(suite) if isinstance(suite, str) else suite,
            Path(out_dir),
            executor,
            quick=quick,
            proposer=proposer,
            retry_failed=retry_failed,
            options=options,
            progress=progress,
            on_result=on_result,
            only=only,
            rerun=rerun,
        )


def selected_runs(
    specs: Sequence[RunSpec], only: Callable[[RunSpec], bool] | None
) -> tuple[list[RunSpec], set[str]]:
    """The runs to consider (each once, in suite order) and the ids of those `only` selects
    (None: every run); a selected run's source run in the suite (a transfer's evolution) is
    considered too."""
    runs = unique_runs(list(specs))
    chosen = {s.run_id for s in runs if only is None or only(s)}
    needed = set(chosen)
    frontier = [s for s in runs if s.run_id in chosen]
    while frontier:
        source = frontier.pop().source
        if source is not None and source.run_id not in needed:
            needed.add(source.run_id)
            frontier.append(source)
    return [s for s in runs if s.run_id in needed], chosen


def _run_suite(
    suite: Suite,
    out: Path,
    executor: Executor | None,
    *,
    quick: bool,
    proposer: str,
    retry_failed: bool,
    options: RunOptions | None,
    progress: bool,
    on_result: Callable[[RunSpec, dict[str, Any]], None] | None,
    only: Callable[[RunSpec], bool] | None,
    rerun: bool = False,
) -> SuiteOutcome:
    """`run_suite` with the bench directory locked."""
    t_start = time.perf_counter()
    specs = suite.runs(quick=quick, proposer=proposer)
    manifest = write_manifest(out, suite, specs, quick, proposer)
    outcome = SuiteOutcome(out, suite.name, manifest)
    todo = []
    runs, chosen = selected_runs(specs, only)
    for spec in runs:
        done = load_result(out, spec.run_id)
        again = rerun and spec.run_id in chosen and done is not None
        if again:
            shutil.rmtree(BenchDir(out).evolve_dir(spec.run_id).root, ignore_errors=True)
        if again or _needs_run(done, retry_failed):
            todo.append(spec)
        else:
            assert done is not None
            outcome.skipped.append(spec.run_id)
            outcome.status[spec.run_id] = done["status"]
            if done.get("error"):
                outcome.errors[spec.run_id] = str(done["error"])
    log.info(
        "suite %s: %d runs to do, %d done already", suite.name, len(todo), len(outcome.skipped)
    )
    own = executor is None
    executor = executor or LocalExecutor("process")
    opts = asdict(options or RunOptions())
    bar = _Progress(suite.manifest_name(quick), todo, enabled=progress)
    interrupted = True
    try:
        with bar:
            for wave in _waves(todo):
                # longest first, so that the slowest run does not start last (results do not
                # depend on the order: runs are deterministic)
                wave = sorted(wave, key=lambda s: -s.cost)
                items = [(s.to_dict(), str(out), opts) for s in wave]

                def keep(k: int, result: dict[str, Any], wave: list[RunSpec] = wave) -> None:
                    spec = wave[k]
                    store_result(out, result)
                    outcome.executed.append(spec.run_id)
                    outcome.status[spec.run_id] = result["status"]
                    if result.get("error"):
                        outcome.errors[spec.run_id] = str(result["error"])
                    bar.advance(spec, result["status"])
                    if on_result is not None:
                        on_result(spec, result)

                map_keeping(executor, execute_run, items, keep)  # Ctrl-C: the finished are kept
        interrupted = False
    finally:
        if own:
            executor.close()
        outcome.wall_s = time.perf_counter() - t_start
        record_session(out, suite.manifest_name(quick), outcome, executor, interrupted)
    return outcome


def record_session(
    out_dir: Path, manifest_name: str, outcome: SuiteOutcome, executor: Executor, stopped: bool
) -> None:
    """Append this call's wall time to the suite's session log (a suite resumed over several
    sessions reports the sum); a session that executed nothing is not recorded."""
    if not outcome.executed and not stopped:
        return
    BenchDir(Path(out_dir)).append_session(
        manifest_name,
        {
            "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "wall_s": round(outcome.wall_s, 1),
            "executed": len(outcome.executed),
            "skipped": len(outcome.skipped),
            "workers": executor.workers,
            "cpu_count": os.cpu_count(),
            "interrupted": stopped,
            **provenance(),
        },
    )


def load_sessions(out_dir: Path, manifest_name: str) -> list[dict[str, Any]]:
    """The suite's session log (one entry per `run_suite` call that did something)."""
    return BenchDir(Path(out_dir)).read_sessions(manifest_name)


class _Progress:
    """A rich progress bar weighted by each run's rough cost, so the ETA means something."""

    def __init__(self, name: str, todo: list[RunSpec], enabled: bool) -> None:
        self.enabled = enabled and bool(todo)
        self.counts = {s: 0 for s in STATUSES}
        self.n = len(todo)
        self.done = 0
        self.name = name
        self._total = sum(s.cost for s in todo)
        self._progress: Any = None
        self._task: Any = None

    def __enter__(self) -> _Progress:
        if self.enabled:
            self._progress = Progress(
                TextColumn("[bold]{task.description}"),
                BarColumn(),
                TextColumn("{task.fields[runs]}"),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
            )
            self._progress.__enter__()
            self._task = self._progress.add_task(
                self.name, total=self._total, runs=self._runs_text()
            )
        return self

    def _runs_text(self) -> str:
        c = self.counts
        return (
            f"{self.done}/{self.n} runs (ok {c['ok']}, missing {c['missing']}, error {c['error']})"
        )

    def advance(self, spec: RunSpec, status: str) -> None:
        self.counts[status] = self.counts.get(status, 0) + 1
        self.done += 1
        if self._progress is not None:
            self._progress.update(self._task, advance=spec.cost, runs=self._runs_text())

    def __exit__(self, *exc: object) -> None:
        if self._progress is not None:
            self._progress.__exit__(None, None, None)
