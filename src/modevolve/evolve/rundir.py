"""Typed reading and writing of an evolution's run directory.

The layout (every file name) is `modevolve.runlayout`; `RunDir` is that layout plus the files'
types: `RunConfig` (`config.json`), `RunSummary` (`summary.json`), individuals, generations,
convergence and the best individual.
"""

from __future__ import annotations

import csv
import logging
from collections.abc import Mapping, Sequence
from contextlib import AbstractContextManager
from pathlib import Path
from typing import (
    Any,
    NotRequired,  # pydantic validates it on Python 3.11
    cast,
)

from pydantic import TypeAdapter, ValidationError
from typing_extensions import TypedDict

from modevolve.atomic import atomic_open, write_json_atomic, write_text_atomic
from modevolve.dirlock import locked
from modevolve.dispatch.code_objective import FALLBACK_MARKER, StepwiseObjective
from modevolve.dispatch.replay_manifest import ReplayManifest, write_manifest
from modevolve.errors import DataError
from modevolve.evolve.individual import Individual
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE
from modevolve.runlayout import RunLayout, Subpath
from modevolve.userfiles import plain, read_csv, read_json

log = logging.getLogger(__name__)


class RunConfig(TypedDict):
    """`config.json`: a resume must match it (see `evolve.run`)."""

    settings: dict[str, Any]
    scenario: dict[str, Any]
    scenario_hash: str
    proposer: str
    meta: dict[str, Any]
    provenance: dict[str, Any]
    reposition: NotRequired[str]  # "evolved" (`evolve --reposition evolved`), else absent
    #: With `--train-seeds` (`instance_sets`): the shape and the sets' scenario seeds.
    shape: NotRequired[str]
    sets: NotRequired[dict[str, list[int]]]
    #: With `--budget`: simulations of one training instance the search may use.
    budget: NotRequired[int]


class RunSummary(TypedDict):
    """`summary.json` of a finished run (waits in minutes, fitness in seconds)."""

    scenario: str
    city: str
    proposer: str
    best_individual: int
    best_fitness: float | None
    best_mean_wait_min: float | None
    default_mean_wait_min: float
    first_job_wait_mean_wait_min: float
    best_objective_file: str
    best_steps_dir: str
    evaluations: int
    llm_calls: int
    queries: int
    cached_queries: int
    tokens: int
    error_rate: float
    errors_by_kind: dict[str, int]
    failed_runs: int
    wall_s: float
    scenario_hash: str
    settings: dict[str, Any]
    provenance: dict[str, Any]
    #: Only with `--reposition evolved`: the reference first-job-wait + lp and the best's file.
    reposition: NotRequired[str]
    first_job_wait_lp_mean_wait_min: NotRequired[float]
    best_reposition_file: NotRequired[str]
    # With instance sets or a budget (`instance_sets.HELD_OUT_KEYS` and what selected):
    train_mean_wait_min: NotRequired[float | None]
    validate_mean_wait_min: NotRequired[float | None]
    test_mean_wait_min: NotRequired[float | None]
    test_per_instance: NotRequired[list[dict[str, Any]]]
    budget: NotRequired[int | None]
    sets: NotRequired[dict[str, list[int]]]
    validated: NotRequired[list[dict[str, Any]]]
    validation_simulations: NotRequired[int]
    test_simulations: NotRequired[int]
    test_llm_calls: NotRequired[int]
    test_references: NotRequired[dict[str, float]]


#: The summary keys that describe the search (a bench result's `search` holds them, in order).
SEARCH_KEYS: tuple[str, ...] = (
    "proposer",
    "best_individual",
    "best_fitness",
    "best_mean_wait_min",
    "default_mean_wait_min",
    "first_job_wait_mean_wait_min",
    "evaluations",
    "llm_calls",
    "queries",
    "cached_queries",
    "tokens",
    "error_rate",
    "errors_by_kind",
    "failed_runs",
)

#: A row of `convergence.csv` as read back: every column a float, an empty cell None.
ConvergenceRow = dict[str, float | None]
#: The columns `convergence.csv` must have (`modevolve report` shows them).
CONVERGENCE_COLUMNS = ("generation", "best_fitness", "mean_fitness", "queries", "errors")


def _cell_float(text: str, where: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise DataError(f"{where}: {plain(text.strip())} is not a number") from None


def _validated(kind: Any, file: Path) -> Any:
    """JSON `file` checked against the TypedDict `kind` (its keys and their types)."""
    data = read_json(file)
    try:
        return TypeAdapter(kind).validate_python(data)
    except ValidationError as e:
        first = e.errors()[0]
        where = ".".join(str(x) for x in first["loc"]) or "the file"
        raise DataError(
            f"{file}: {where}: {first['msg']} (got {plain(first.get('input'))})"
        ) from None


class RunDir(RunLayout):
    """An evolution's run directory (the folder need not exist yet): its layout
    (`runlayout.RunLayout`) and the typed reading and writing of its files."""

    # -- state

    def lock(self) -> AbstractContextManager[None]:
        """Hold the run directory while writing it: a second writer is refused, naming this
        process (`modevolve.dirlock`)."""
        return locked(self.root, "run directory")

    def has_scenario(self) -> bool:
        return (self.scenario_dir / "passengers.csv").exists()

    def is_finished(self) -> bool:
        """Config, summary and convergence are there (what `modevolve report` needs)."""
        return all(p.is_file() for p in (self.config_file, self.summary_file, self.convergence_csv))

    # -- config and progress

    def read_config(self) -> RunConfig:
        """The run's config (a `DataError`, a ValueError, when absent, unreadable or not an
        object with the config's keys)."""
        return cast(RunConfig, _validated(RunConfig, self.config_file))

    def write_config(self, config: RunConfig) -> None:
        write_json_atomic(self.config_file, config)

    def passengers(self) -> int | None:
        """The scenario's number of passengers (from the config), None when unknown."""
        try:
            n = int(self.read_config()["scenario"]["passengers"])
        except (OSError, ValueError, KeyError, TypeError):
            return None
        return n if n > 0 else None

    def read_spent(self) -> float:
        """Wall time spent in the run so far (0 when unknown)."""
        try:
            return float(read_json(self.progress_file)["wall_s"])
        except (OSError, ValueError, KeyError, TypeError):
            return 0.0

    def write_progress(self, wall_s: float) -> None:
        write_json_atomic(self.progress_file, {"wall_s": wall_s})

    # -- individuals and generations

    def read_individual(self, ind_id: int) -> Individual | None:
        """An evaluated individual; None when absent or unreadable (it is evaluated again)."""
        path = self.individual_file(ind_id)
        if not path.exists():
            return None
        try:
            return Individual.from_dict(read_json(path))
        except (OSError, ValueError, TypeError, KeyError):
            log.warning("ignoring unreadable individual file %s (it will be re-evaluated)", path)
            return None

    def write_individual(self, ind: Individual) -> None:
        write_json_atomic(self.individual_file(ind.id), ind.to_dict())

    def forget_individual(self, ind_id: int) -> None:
        self.individual_file(ind_id).unlink(missing_ok=True)

    def write_generation(self, generation: int, doc: Mapping[str, Any]) -> None:
        write_json_atomic(self.generation_file(generation), dict(doc))

    # -- convergence

    def write_convergence(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """One row per generation; the columns are the first row's keys."""
        with atomic_open(self.convergence_csv, newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)

    def read_convergence(self) -> list[ConvergenceRow]:
        """The convergence rows (none when the file is absent)."""
        if not self.convergence_csv.is_file():
            return []
        file = self.convergence_csv
        rows = [r for r in read_csv(file) if r]
        header = [h.strip() for h in rows[0]] if rows else []
        missing = [c for c in CONVERGENCE_COLUMNS if c not in header]
        if missing:
            raise DataError(f"{file}, row 1: missing column(s) {', '.join(missing)}")
        out = []
        for r, row in enumerate(rows[1:], start=2):
            if len(row) != len(header):
                raise DataError(f"{file}, row {r}: expected {len(header)} fields, got {len(row)}")
            out.append(
                {
                    k: _cell_float(v, f"{file}, row {r}, column {k}") if v.strip() else None
                    for k, v in zip(header, row, strict=True)
                }
            )
        return out

    # -- best individual and summary

    def write_best(self, best: Individual, manifest: ReplayManifest | None = None) -> Path:
        """`best/objective.txt` (the first valid objective), one file per step that `simulate
        --objective` replays exactly (a step whose program was never used gets the marked
        default), the steps' `manifest` (`replay.json`, when given) and `best/individual.json`;
        returns the objective file."""
        steps_dir = self.best_steps_dir
        steps_dir.mkdir(parents=True, exist_ok=True)
        for old in steps_dir.glob("step_*.txt"):
            old.unlink()
        first = None
        for s in best.steps:
            if s.ok and s.objective_code:
                first = first or s.objective_code
            if s.objective_code and not s.fallback:  # used at the step (maybe not every round)
                text = s.objective_code
            else:
                text = f"{FALLBACK_MARKER}\n{DEFAULT_OBJECTIVE_CODE}"
            write_text_atomic(self.step_file(s.step), text + "\n")
        if manifest is not None:
            write_manifest(steps_dir, manifest)
        obj = self.best_objective_file
        write_text_atomic(obj, (first or DEFAULT_OBJECTIVE_CODE) + "\n")
        write_json_atomic(self.best_individual_file, best.to_dict())
        if best.reposition is not None:  # `simulate --reposition` replays it
            write_text_atomic(self.best_reposition_file, best.reposition)
        return obj

    @property
    def best_reposition_file(self) -> Path:
        """The best individual's repositioning objective (`evolve --reposition evolved`)."""
        return self.best_objective_file.with_name("reposition.py")

    def read_best(self) -> Individual:
        """The best individual (a `DataError` when absent or unreadable)."""
        file = self.best_individual_file
        try:
            return Individual.from_dict(read_json(file))
        except (KeyError, TypeError, ValueError) as e:
            if isinstance(e, DataError):
                raise
            raise DataError(
                f"{file}: not an individual's record ({type(e).__name__}: {e})"
            ) from None

    def best_objective(self) -> StepwiseObjective:
        """The best individual's per-step objectives, read from `best/steps/`."""
        return StepwiseObjective(self.best_steps_dir)

    def read_summary(self) -> RunSummary:
        """The finished run's summary (a `DataError` when absent, unreadable or of the wrong
        shape: every key of `RunSummary`, each of its type)."""
        return cast(RunSummary, _validated(RunSummary, self.summary_file))

    def write_summary(self, summary: RunSummary) -> None:
        """Write the summary, then the progress file with its wall time."""
        write_json_atomic(self.summary_file, summary)
        self.write_progress(summary["wall_s"])


__all__ = ["SEARCH_KEYS", "ConvergenceRow", "RunConfig", "RunDir", "RunSummary", "Subpath"]
