"""The layout of an evolution's run directory, and typed reading and writing of its files.

Layout::

    config.json                  what the run is (settings, scenario, proposer): `RunConfig`
    progress.json                wall time spent so far (a resumed run counts every session)
    scenario/                    the scenario's instance files
    individuals/ind_00000.json   every evaluated individual, written as soon as it is done
    generations/gen_000.json     each generation's convergence row and surviving population
    convergence.csv              one row per generation (written when the run finishes)
    best/objective.txt           the best individual's first valid objective
    best/steps/step_000.txt      its objective per decision step (`simulate --objective`)
    best/steps/replay.json       how to replay them exactly (`dispatch.replay_manifest`)
    best/individual.json         the best individual
    summary.json                 the finished run's summary: `RunSummary`
    llm_cache/                   the LLM answers of a bench run (`--proposer llm`)
    report.md, convergence.png   written by `modevolve report RUN_DIR`
"""

from __future__ import annotations

import csv
import json
import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict, cast

from modevolve.atomic import write_json_atomic
from modevolve.dispatch.code_objective import FALLBACK_MARKER, StepwiseObjective
from modevolve.dispatch.replay_manifest import ReplayManifest, write_manifest
from modevolve.evolve.individual import Individual
from modevolve.prompts import DEFAULT_OBJECTIVE_CODE

log = logging.getLogger(__name__)


class RunConfig(TypedDict):
    """`config.json`: a resume must match it (see `evolve.run`)."""

    settings: dict[str, Any]
    scenario: dict[str, Any]
    scenario_hash: str
    proposer: str
    meta: dict[str, Any]
    provenance: dict[str, Any]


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


class Subpath:
    """A path under a directory object's `root`, read as an attribute: ``rd.config_file`` is
    the file in that run directory, ``RunDir.config_file`` the path relative to any."""

    def __init__(self, *parts: str) -> None:
        self.parts = parts

    def __get__(self, obj: Any, owner: type | None = None) -> Path:
        return Path(*self.parts) if obj is None else Path(obj.root).joinpath(*self.parts)


@dataclass(frozen=True)
class RunDir:
    """An evolution's run directory (the folder need not exist yet)."""

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))  # a str is welcome too

    # -- paths

    config_file = Subpath("config.json")
    progress_file = Subpath("progress.json")
    summary_file = Subpath("summary.json")
    convergence_csv = Subpath("convergence.csv")
    convergence_png = Subpath("convergence.png")
    report_md = Subpath("report.md")
    scenario_dir = Subpath("scenario")
    individuals_dir = Subpath("individuals")
    generations_dir = Subpath("generations")
    best_dir = Subpath("best")
    best_steps_dir = Subpath("best", "steps")
    best_objective_file = Subpath("best", "objective.txt")
    best_individual_file = Subpath("best", "individual.json")
    llm_cache_dir = Subpath("llm_cache")

    # -- state

    def has_config(self) -> bool:
        return self.config_file.is_file()

    def has_scenario(self) -> bool:
        return (self.scenario_dir / "passengers.csv").exists()

    def is_finished(self) -> bool:
        """Config, summary and convergence are there (what `modevolve report` needs)."""
        return all(p.is_file() for p in (self.config_file, self.summary_file, self.convergence_csv))

    # -- config and progress

    def read_config(self) -> RunConfig:
        """The run's config (raises OSError or ValueError when absent or unreadable)."""
        return cast(RunConfig, json.loads(self.config_file.read_text(encoding="utf-8")))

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
            return float(json.loads(self.progress_file.read_text("utf-8"))["wall_s"])
        except (OSError, ValueError, KeyError, TypeError):
            return 0.0

    def write_progress(self, wall_s: float) -> None:
        write_json_atomic(self.progress_file, {"wall_s": wall_s})

    # -- individuals and generations

    def individual_file(self, ind_id: int) -> Path:
        """`individuals/ind_00042.json`."""
        return self.individuals_dir / f"ind_{ind_id:05d}.json"

    def read_individual(self, ind_id: int) -> Individual | None:
        """An evaluated individual; None when absent or unreadable (it is evaluated again)."""
        path = self.individual_file(ind_id)
        if not path.exists():
            return None
        try:
            return Individual.from_dict(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, TypeError, KeyError):
            log.warning("ignoring unreadable individual file %s (it will be re-evaluated)", path)
            return None

    def write_individual(self, ind: Individual) -> None:
        write_json_atomic(self.individual_file(ind.id), ind.to_dict())

    def forget_individual(self, ind_id: int) -> None:
        self.individual_file(ind_id).unlink(missing_ok=True)

    def generation_file(self, generation: int) -> Path:
        return self.generations_dir / f"gen_{generation:03d}.json"

    def write_generation(self, generation: int, doc: Mapping[str, Any]) -> None:
        write_json_atomic(self.generation_file(generation), dict(doc))

    # -- convergence

    def write_convergence(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """One row per generation; the columns are the first row's keys."""
        with self.convergence_csv.open("w", newline="", encoding="utf-8") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)

    def read_convergence(self) -> list[ConvergenceRow]:
        """The convergence rows (none when the file is absent)."""
        if not self.convergence_csv.is_file():
            return []
        with self.convergence_csv.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.DictReader(fh))
        return [{k: float(v) if v not in ("", None) else None for k, v in r.items()} for r in rows]

    # -- best individual and summary

    def step_file(self, step: int) -> Path:
        return self.best_steps_dir / f"step_{step:03d}.txt"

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
            self.step_file(s.step).write_text(text + "\n", encoding="utf-8")
        if manifest is not None:
            write_manifest(steps_dir, manifest)
        obj = self.best_objective_file
        obj.write_text((first or DEFAULT_OBJECTIVE_CODE) + "\n", encoding="utf-8")
        write_json_atomic(self.best_individual_file, best.to_dict())
        return obj

    def read_best(self) -> Individual:
        """The best individual (raises OSError or ValueError when absent or unreadable)."""
        return Individual.from_dict(json.loads(self.best_individual_file.read_text("utf-8")))

    def best_objective(self) -> StepwiseObjective:
        """The best individual's per-step objectives, read from `best/steps/`."""
        return StepwiseObjective(self.best_steps_dir)

    def read_summary(self) -> RunSummary:
        """The finished run's summary (raises OSError or ValueError when absent or unreadable)."""
        return cast(RunSummary, json.loads(self.summary_file.read_text(encoding="utf-8")))

    def write_summary(self, summary: RunSummary) -> None:
        """Write the summary, then the progress file with its wall time."""
        write_json_atomic(self.summary_file, summary)
        self.write_progress(summary["wall_s"])


__all__ = ["SEARCH_KEYS", "ConvergenceRow", "RunConfig", "RunDir", "RunSummary", "Subpath"]
