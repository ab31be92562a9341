"""Train / validate / test instance sets, the budget unit and the held-out summary keys, shared by
every search (the hybrid `evolve`, FunSearch, EoH).

A search runs on a *training set* of instances (scenario seeds of one shape), picks what it
returns by its score on a *validation set* and is reported on a *test set* it never saw. An
instance is the generated scenario of a shape (`S2`, `P65_C80_T600`, `DAY_P20000_C400`) drawn
with its *scenario seed*, which is separate from the method's own `--seed`: `S2` with scenario
seed 3 is `P65_C80_T600` generated with seed 3 (the suite's fixed instance, the released one for
S2, is what `S2` without a scenario seed means).

The budget unit is one simulation of one training instance: a candidate scored on K training
instances costs K (`affordable`). Every candidate of a search sees the same training instances
with the same level-1 tie seeds (common random numbers, `TrainingInstance`), so that two
fitnesses differ by the candidates, not by the draw.
"""

from __future__ import annotations

import re
import statistics
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from modevolve.cities import City, load_city
from modevolve.errors import ModevolveError
from modevolve.scenarios import (
    DAY_NAME,
    MAX_SEED,
    SUITE,
    Scenario,
    day_taxi_start,
    day_window,
    make_day_scenario,
    make_scenario,
)
from modevolve.sim import Planner, Semantics, simulate

#: The most seeds one set may name (a range like 0-4 is five).
MAX_SET_SIZE = 10_000
#: How many of a search's best training candidates the validation set ranks (without a
#: validation set the best training score picks).
VALIDATE_TOP = 3
#: The summary keys every search writes, with the same names (None where a set is absent).
HELD_OUT_KEYS: tuple[str, ...] = (
    "train_mean_wait_min",
    "validate_mean_wait_min",
    "test_mean_wait_min",
    "test_per_instance",
    "evaluations",
    "llm_calls",
)

_PART = re.compile(r"^(\d+)(?:-(\d+))?$")
_SHAPE = re.compile(r"^P(\d+)_C(\d+)_T(\d+)$")


def parse_seed_range(text: str, option: str = "--seeds") -> tuple[int, ...]:
    """`"0-4"` -> (0, 1, 2, 3, 4); `"7"` -> (7,); `"0-4,9"` -> (0, 1, 2, 3, 4, 9). Seeds keep the
    order given; a ModevolveError names `option` for an empty part, a descending range, a seed
    given twice or outside [0, MAX_SEED], or more than MAX_SET_SIZE seeds."""
    parts = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in parts):
        raise ModevolveError(f"{option} {text!r}: give seeds like 0-4, 7 or 0-4,9 (no empty parts)")
    seeds: list[int] = []
    for part in parts:
        m = _PART.match(part)
        if m is None:
            raise ModevolveError(
                f"{option} {text!r}: {part!r} is not a seed or a range A-B of whole numbers "
                "(like 0-4, 7 or 0-4,9)"
            )
        low = int(m.group(1))
        high = int(m.group(2)) if m.group(2) is not None else low
        if high < low:
            raise ModevolveError(f"{option} {text!r}: the range {part} runs backwards")
        if high > MAX_SEED:
            raise ModevolveError(f"{option} {text!r}: seeds are 0 to {MAX_SEED}, got {high}")
        if len(seeds) + high - low + 1 > MAX_SET_SIZE:
            raise ModevolveError(f"{option} {text!r}: at most {MAX_SET_SIZE:,} seeds")
        seeds.extend(range(low, high + 1))
    twice = sorted(s for s, n in Counter(seeds).items() if n > 1)
    if twice:
        shown = ", ".join(str(s) for s in twice[:5])
        raise ModevolveError(f"{option} {text!r}: seed(s) {shown} given more than once")
    return tuple(seeds)


@dataclass(frozen=True)
class TrainingInstance:
    """One training instance as every candidate sees it: the scenario seed and the level-1 tie
    seed (None: level-1 ties are broken the deterministic way, as a run without sets does)."""

    scenario_seed: int
    tie_seed: int | None = None


@dataclass(frozen=True)
class InstanceSets:
    """The scenario seeds of the training, validation and test sets (each may be empty: without
    a training set the search runs on its one scenario, without a validation set the best
    training score picks, without a test set there is no test score). The sets are disjoint."""

    train: tuple[int, ...] = ()
    validate: tuple[int, ...] = ()
    test: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        named: tuple[tuple[str, tuple[int, ...]], ...] = (
            ("--train-seeds", self.train),
            ("--validate-seeds", self.validate),
            ("--test-seeds", self.test),
        )
        for i, (a, sa) in enumerate(named):
            for b, sb in named[i + 1 :]:
                both = sorted(set(sa) & set(sb))
                if both:
                    shown = ", ".join(str(s) for s in both[:5])
                    raise ModevolveError(
                        f"{a} and {b} share scenario seed(s) {shown}: held-out instances must "
                        "not be searched on"
                    )
        if (self.validate or self.test) and not self.train:
            raise ModevolveError(
                "--validate-seeds and --test-seeds need --train-seeds (the instances searched on)"
            )

    @classmethod
    def from_options(
        cls, train: str | None, validate: str | None = None, test: str | None = None
    ) -> InstanceSets:
        """The sets from the command-line texts (None: not given)."""

        def parsed(text: str | None, option: str) -> tuple[int, ...]:
            return () if text is None else parse_seed_range(text, option)

        return cls(
            parsed(train, "--train-seeds"),
            parsed(validate, "--validate-seeds"),
            parsed(test, "--test-seeds"),
        )

    @property
    def active(self) -> bool:
        """A training set is given (else the search runs as it did before sets)."""
        return bool(self.train)

    def training(self) -> tuple[TrainingInstance, ...]:
        """The training instances, the same for every candidate (common random numbers)."""
        return tuple(TrainingInstance(s) for s in self.train)

    def to_dict(self) -> dict[str, list[int]]:
        return {"train": list(self.train), "validate": list(self.validate), "test": list(self.test)}


def is_generated_shape(shape: str) -> bool:
    """`shape` names instances a scenario seed draws: S1..S9, `P65_C80_T600`, a day."""
    return shape.upper() in SUITE or bool(_SHAPE.match(shape) or DAY_NAME.match(shape))


def instance_scenario(
    city: City | str, shape: str, scenario_seed: int, horizon: int | None = None
) -> Scenario:
    """The instance of `shape` drawn with `scenario_seed`, with the paper's generator
    (`scenarios.make_scenario`; a day with `make_day_scenario`). S1..S9 name their sizes: `S2`
    with seed 3 is `P65_C80_T600` with seed 3. `horizon` as `--horizon` (a shorter window)."""
    if isinstance(city, str):
        city = load_city(city)
    if shape.upper() in SUITE:
        p, c, t = SUITE[shape.upper()]
        return make_scenario(city, p, c, horizon or t, seed=scenario_seed)
    m = _SHAPE.match(shape)
    if m:
        p, c, t = (int(x) for x in m.groups())
        return make_scenario(city, p, c, horizon or t, seed=scenario_seed)
    day = DAY_NAME.match(shape)
    if day:
        p, c = int(day.group(1)), int(day.group(2))
        window = day_window(shape)
        start = day_taxi_start(shape)
        return make_day_scenario(
            city, p, c, seed=scenario_seed, horizon=horizon, window=window, taxi_start=start
        )
    raise ModevolveError(
        f"--scenario {shape!r}: a scenario seed draws an instance of a shape (S1..S9, a name "
        "like P65_C80_T600 or DAY_P20000_C400), not of an instance folder"
    )


def set_scenarios(
    city: City | str, shape: str, seeds: Sequence[int], horizon: int | None = None
) -> tuple[Scenario, ...]:
    """The instances of `shape` with these scenario seeds, in order."""
    if isinstance(city, str):
        city = load_city(city)
    return tuple(instance_scenario(city, shape, s, horizon) for s in seeds)


def affordable(budget: int, per_candidate: int) -> int:
    """How many candidates a budget of `budget` single-instance simulations scores when each
    costs `per_candidate` (K training instances); never more than the budget allows."""
    if budget < 1:
        raise ModevolveError(f"--budget must be at least 1, got {budget}")
    if budget < per_candidate:
        raise ModevolveError(
            f"--budget {budget} cannot score one candidate on {per_candidate} training "
            f"instances (each costs one simulation per instance); give at least {per_candidate}"
        )
    return budget // per_candidate


def mean_waits(
    scenarios: Sequence[Scenario],
    make_planner: Callable[[Scenario], Planner],
    semantics: Semantics,
    interval: int | None = None,
) -> tuple[float, ...]:
    """The mean wait (min) of a fresh planner from `make_planner` on each scenario."""
    return tuple(
        float(simulate(sc, make_planner(sc), semantics, interval).mean_wait_min) for sc in scenarios
    )


def held_out_summary(
    *,
    train: Sequence[float | None],
    validate: Sequence[float | None] = (),
    test: Mapping[int, float | None] | None = None,
    evaluations: int,
    llm_calls: int,
) -> dict[str, Any]:
    """The summary keys `HELD_OUT_KEYS`: the returned policy's mean wait (min) over each set
    (None where a set is absent, or a run on one of its instances broke), its test waits per
    scenario seed, and the search's cost."""

    def mean(values: Sequence[float | None]) -> float | None:
        if not values or any(v is None for v in values):
            return None
        return statistics.fmean(float(v) for v in values if v is not None)

    tests = dict(test or {})
    return {
        "train_mean_wait_min": mean(train),
        "validate_mean_wait_min": mean(validate),
        "test_mean_wait_min": mean(list(tests.values())),
        "test_per_instance": [{"scenario_seed": s, "mean_wait_min": w} for s, w in tests.items()],
        "evaluations": evaluations,
        "llm_calls": llm_calls,
    }


__all__ = [
    "HELD_OUT_KEYS",
    "MAX_SET_SIZE",
    "VALIDATE_TOP",
    "InstanceSets",
    "TrainingInstance",
    "affordable",
    "held_out_summary",
    "instance_scenario",
    "is_generated_shape",
    "mean_waits",
    "parse_seed_range",
    "set_scenarios",
]
