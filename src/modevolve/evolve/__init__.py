"""Harmony search over prompts: individuals, operators, parallel evaluation, run directories."""

from modevolve.evolve.executor import Executor, LocalExecutor
from modevolve.evolve.harmony import StepPlan, plan_individual, ranked, select_parent, survivors
from modevolve.evolve.individual import Individual, StepRecord
from modevolve.evolve.run import EvolveResult, evolve, replay_best, write_best
from modevolve.evolve.settings import EvolveSettings, load_evolve_settings

__all__ = [
    "EvolveResult",
    "EvolveSettings",
    "Executor",
    "Individual",
    "LocalExecutor",
    "StepPlan",
    "StepRecord",
    "evolve",
    "load_evolve_settings",
    "plan_individual",
    "ranked",
    "replay_best",
    "select_parent",
    "survivors",
    "write_best",
]
