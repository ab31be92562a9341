"""The hybrid's instance sets in process: common random numbers (every candidate sees the same
training instances with the same tie seeds), the budget is never exceeded, and the returned
policy re-applied to a training instance gives its training score again."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from modevolve.cities import load_city
from modevolve.evolve import EvolveSettings, evolve
from modevolve.evolve import run as run_module
from modevolve.evolve.executor import LocalExecutor
from modevolve.evolve.heldout import HeldOut, budget_settings, generation_sizes
from modevolve.evolve.policy import apply_policy, read_policy
from modevolve.evolve.run import scenario_fingerprint
from modevolve.instance_sets import InstanceSets
from modevolve.proposers import OfflineProposer

SHAPE = "P20_C10_T300"


def _held_out(train: str, validate: str | None = None, test: str | None = None) -> HeldOut:
    sets = InstanceSets.from_options(train, validate, test)
    return HeldOut.build(load_city("nyc"), SHAPE, sets)


def test_every_candidate_sees_the_same_instances_and_tie_seeds(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: dict[int, list[tuple[str, tuple[int, int]]]] = {}
    real = run_module.evaluate_instance

    def spy(scenario, instance, task, proposer, settings):  # type: ignore[no-untyped-def]
        pair = (scenario_fingerprint(scenario), (instance.scenario_seed, instance.tie_seed))
        calls.setdefault(task.individual, []).append(pair)
        return real(scenario, instance, task, proposer, settings)

    monkeypatch.setattr(run_module, "evaluate_instance", spy)
    held = _held_out("0-2")
    settings = EvolveSettings(population=2, iterations=1, workers=1)
    result = evolve(
        held.train[0],
        OfflineProposer(0),
        settings,
        tmp_path / "run",
        executor=LocalExecutor("serial"),
        held_out=held,
    )
    # The serial executor runs a candidate's instances in the set's order, one item each.
    seen = {ind: tuple(zip(*pairs, strict=True)) for ind, pairs in calls.items()}
    assert len(seen) == 4  # every candidate was scored through the sets
    assert len(set(seen.values())) == 1  # ... on the very same instances and tie seeds
    fingerprints, instances = next(iter(seen.values()))
    assert [s for s, _ in instances] == [0, 1, 2]
    assert fingerprints == tuple(scenario_fingerprint(sc) for sc in held.train)
    assert len(set(fingerprints)) == 3  # three different instances
    best = result.best
    assert best.fitness == pytest.approx(sum(i.fitness or 0 for i in best.instances) / 3)
    assert result.summary["evaluations"] == 12


@pytest.mark.parametrize("population", [1, 2, 5, 10])
@pytest.mark.parametrize("k", [1, 2, 5])
def test_the_budget_is_spent_exactly_and_never_exceeded(population: int, k: int) -> None:
    base = EvolveSettings(population=population, iterations=3)
    for budget in range(k, 80):
        sizes = generation_sizes(base, budget, k)
        assert sum(sizes) * k <= budget and budget - sum(sizes) * k < k
        assert len(sizes) >= 2 or sum(sizes) == 1  # at least two generations where it fits
        settings = budget_settings(base, budget, k)
        assert generation_sizes(settings, budget, k) == sizes  # a resume plans the same
        assert settings.iterations == len(sizes) - 1 and settings.population == sizes[0]
    assert generation_sizes(base, None, k) == (population,) * 4


def test_a_budget_run_stops_at_its_budget(tmp_path: Path) -> None:
    held = _held_out("0-1", test="5")
    settings = EvolveSettings(population=5, workers=1)
    result = evolve(
        held.train[0],
        OfflineProposer(0),
        settings,
        tmp_path / "run",
        executor=LocalExecutor("serial"),
        held_out=held,
        budget=7,
    )
    s = result.summary
    assert s["evaluations"] == 6 and s["budget"] == 7
    assert len(list((tmp_path / "run" / "individuals").glob("ind_*.json"))) == 3
    assert s["test_per_instance"][0]["scenario_seed"] == 5
    # the policy on the test instance is the summary's test score, and on a training instance
    # its training score: the same genes, the same proposer, the same query seeds
    policy = read_policy(tmp_path / "run")
    test = apply_policy(policy, held.test[0], OfflineProposer(0)).result.mean_wait_min
    assert test == s["test_per_instance"][0]["mean_wait_min"]
    first = apply_policy(policy, held.train[0], OfflineProposer(0)).result.total_wait_s
    assert first == result.best.instances[0].fitness


def test_instance_items_on_two_processes_give_the_serial_run(tmp_path: Path) -> None:
    # Each (candidate, training instance) is its own executor item; the pieces are merged back
    # in the set's order, so the workers' finishing order changes nothing.
    held = _held_out("0-2", validate="3-4", test="5")
    settings = EvolveSettings(population=3, iterations=1, workers=2)
    runs = {
        kind: evolve(
            held.train[0],
            OfflineProposer(0),
            settings,
            tmp_path / kind,
            executor=LocalExecutor(kind, workers=2),
            held_out=held,
        )
        for kind in ("serial", "process")
    }
    serial, parallel = runs["serial"], runs["process"]

    def brief(ind: Any) -> tuple[Any, ...]:
        return (ind.id, ind.fitness, ind.mean_wait_min, ind.instances, ind.waits)

    assert [brief(i) for i in serial.population] == [brief(i) for i in parallel.population]
    assert brief(serial.best) == brief(parallel.best)
    assert [i.scenario_seed for i in serial.best.instances] == [0, 1, 2]
    keys = ("train_mean_wait_min", "validate_mean_wait_min", "test_per_instance")
    assert {k: serial.summary[k] for k in keys} == {k: parallel.summary[k] for k in keys}
