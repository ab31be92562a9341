"""The hybrid's instance sets and budget (`evolve --train-seeds/--validate-seeds/--test-seeds
--budget`; the shared parts are `modevolve.instance_sets`).

Budget (docs/policies.md): `--budget N` allows M = N // K candidates when each is scored on K
training instances. The population is min(P, max(1, M // 2)) (P: `--population` or the
preset's), so that at least two generations evolve; the generations are full except the last,
which holds the remainder, and the search stops after exactly M candidates (K * M <= N
simulations; the rest of N, less than K, is not spent).

Selection: without a validation set the best training fitness is returned; with one, the
`VALIDATE_TOP` best candidates by training fitness (of every candidate evaluated) are run on
the validation instances and the lowest validation mean wait is returned (ties: the better
training fitness). The test set scores only the returned policy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from modevolve.cities import City
from modevolve.errors import ModevolveError
from modevolve.evolve.settings import EvolveSettings
from modevolve.instance_sets import (
    InstanceSets,
    TrainingInstance,
    affordable,
    is_generated_shape,
    set_scenarios,
)
from modevolve.scenarios import Scenario


@dataclass(frozen=True)
class HeldOut:
    """A run's instance sets and their scenarios (`shape` is `--scenario`, like `S2`)."""

    sets: InstanceSets
    shape: str
    train: tuple[Scenario, ...]
    validate: tuple[Scenario, ...]
    test: tuple[Scenario, ...]

    @classmethod
    def build(
        cls, city: City, shape: str, sets: InstanceSets, horizon: int | None = None
    ) -> HeldOut:
        if not is_generated_shape(shape):
            raise ModevolveError(
                f"--train-seeds: --scenario {shape!r} must be a shape whose instances a seed "
                "draws (S1..S9, a name like P65_C80_T600 or DAY_P20000_C400)"
            )
        return cls(
            sets,
            shape,
            set_scenarios(city, shape, sets.train, horizon),
            set_scenarios(city, shape, sets.validate, horizon),
            set_scenarios(city, shape, sets.test, horizon),
        )

    def training(self) -> tuple[TrainingInstance, ...]:
        return self.sets.training()

    def instances_of(self, seeds: Sequence[int]) -> tuple[TrainingInstance, ...]:
        """Validation or test instances as training ones are run (the same tie seeds)."""
        return tuple(TrainingInstance(s) for s in seeds)


def generation_sizes(settings: EvolveSettings, budget: int | None, k: int) -> tuple[int, ...]:
    """How many candidates each generation makes: P for 1 + iterations generations without a
    budget; under `budget` with K = `k` training instances, the module docstring's rule."""
    if budget is None:
        return (settings.population,) * (settings.iterations + 1)
    m = affordable(budget, k)
    n = min(settings.population, max(1, m // 2))
    return (n,) * (m // n) + ((m % n,) if m % n else ())


def budget_settings(settings: EvolveSettings, budget: int | None, k: int) -> EvolveSettings:
    """`settings` with the population and iterations a budget sets (unchanged without one)."""
    if budget is None:
        return settings
    sizes = generation_sizes(settings, budget, k)
    return settings.model_copy(update={"population": sizes[0], "iterations": len(sizes) - 1})


__all__ = ["HeldOut", "budget_settings", "generation_sizes"]
