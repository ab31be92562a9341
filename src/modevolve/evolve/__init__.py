"""Harmony search over prompts: individuals, operators, parallel evaluation, run directories.

The package is callable: `modevolve.evolve(scenario, proposer, ...)` is `evolve.run.evolve`, so
the public function and the package share the name without one hiding the other (both
`import modevolve.evolve.run` and `from modevolve.evolve import evolve` work).
"""

import sys
import types
from typing import Any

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


class _CallablePackage(types.ModuleType):
    """This package, callable as its `evolve` function."""

    def __call__(self, *args: Any, **kwargs: Any) -> EvolveResult:
        return evolve(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
