"""The layout of an evolution's run directory: every file name in it, declared once.

Layout::

    config.json                  what the run is (settings, scenario, proposer)
    progress.json                wall time spent so far (a resumed run counts every session)
    scenario/                    the scenario's instance files
    individuals/ind_00000.json   every evaluated individual, written as soon as it is done
    generations/gen_000.json     each generation's convergence row and surviving population
    convergence.csv              one row per generation (written when the run finishes)
    best/objective.txt           the best individual's first valid objective
    best/steps/step_000.txt      its objective per decision step (`simulate --objective`)
    best/steps/replay.json       how to replay them exactly (`dispatch.replay_manifest`)
    best/individual.json         the best individual
    best/policy.json             its genes, to apply to any instance (`evolve.policy`)
    summary.json                 the finished run's summary
    llm_cache/                   the LLM answers of a bench run (`--proposer llm`)
    report.md, convergence.png   written by `modevolve report RUN_DIR`

`RunLayout` is the paths only, for every layer that reads a run (dispatch replays its best
steps, proposers replay its answers); `evolve.rundir.RunDir` adds the typed reading and writing.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: The replay manifest's file name inside a steps folder (`best/steps/replay.json`).
MANIFEST_NAME = "replay.json"
#: How many levels above a steps folder its run directory may lie (`RUN/best/steps` is two; a
#: copied folder may sit one deeper).
RUN_LEVELS_ABOVE = 3


class Subpath:
    """A path under a directory object's `root`, read as an attribute: ``rd.config_file`` is
    the file in that run directory, ``RunLayout.config_file`` the path relative to any."""

    def __init__(self, *parts: str) -> None:
        self.parts = parts

    def __get__(self, obj: Any, owner: type | None = None) -> Path:
        return Path(*self.parts) if obj is None else Path(obj.root).joinpath(*self.parts)


@dataclass(frozen=True)
class RunLayout:
    """The paths of an evolution's run directory (the folder need not exist yet)."""

    root: Path

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", Path(self.root))  # a str is welcome too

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
    best_policy_file = Subpath("best", "policy.json")
    best_manifest_file = Subpath("best", "steps", MANIFEST_NAME)
    llm_cache_dir = Subpath("llm_cache")

    def individual_file(self, ind_id: int) -> Path:
        """`individuals/ind_00042.json`."""
        return self.individuals_dir / f"ind_{ind_id:05d}.json"

    def individual_files(self) -> list[Path]:
        """The individuals written so far, in order (none when the folder is absent)."""
        folder = self.individuals_dir
        return sorted(folder.glob("ind_*.json")) if folder.is_dir() else []

    def generation_file(self, generation: int) -> Path:
        return self.generations_dir / f"gen_{generation:03d}.json"

    def step_file(self, step: int) -> Path:
        return self.best_steps_dir / f"step_{step:03d}.txt"

    def has_config(self) -> bool:
        return self.config_file.is_file()

    def looks_like_run(self) -> bool:
        """An evolution's run directory: its config or its individuals are there."""
        return self.root.is_dir() and (self.has_config() or self.individuals_dir.is_dir())


def run_holding(folder: str | Path) -> RunLayout | None:
    """The run directory that holds `folder` (a steps folder: the first of it and the
    `RUN_LEVELS_ABOVE` folders above it with a `config.json`), None when there is none."""
    resolved = Path(folder).resolve()
    for cand in (resolved, *resolved.parents[:RUN_LEVELS_ABOVE]):
        run = RunLayout(cand)
        if run.has_config():
            return run
    return None


__all__ = ["MANIFEST_NAME", "RUN_LEVELS_ABOVE", "RunLayout", "Subpath", "run_holding"]
