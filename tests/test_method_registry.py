"""The method registry: a new method is one planner plus one `register` call, and it then runs
through `run_method` and a suite's `RunSpec` like the package's own methods."""

from __future__ import annotations

import sys
from collections.abc import Iterator

import pytest

from modevolve import registry as methods
from modevolve.dispatch.objectives import MANUAL_OBJECTIVES
from modevolve.dispatch.registry import DISPATCHERS
from modevolve.experiments.runner import execute_run
from modevolve.experiments.suites import RunSpec
from modevolve.registry import (
    REGISTRY,
    Method,
    MethodUnavailable,
    PlannerRequest,
    method_info,
    register,
)
from modevolve.scenarios import make_scenario
from modevolve.sim import Plan, PlanningState


class RoundRobin:
    """Hands the step's requests to the taxis in turn (by id)."""

    name = "round-robin"

    def plan(self, state: PlanningState) -> Plan:
        taxis = sorted(v.id for v in state.vehicles)
        reqs = sorted(state.requests, key=lambda q: (q.time, q.id))
        routes = {v: tuple(q.id for q in reqs[i :: len(taxis)]) for i, v in enumerate(taxis)}
        return Plan({v: r for v, r in routes.items() if r}, {})


def round_robin(request: PlannerRequest) -> RoundRobin:
    return RoundRobin()


@pytest.fixture
def toy() -> Iterator[Method]:
    yield register(Method("toy", "Toy round robin", "Toys", factory=round_robin))
    REGISTRY.unregister("toy")


def test_a_registered_method_runs_and_is_listed(toy: Method) -> None:
    sc = make_scenario("nyc", 8, 3, 600, seed=2)
    res = methods.run_method(sc, "toy")
    assert res.metrics["n_served"] == 8
    assert isinstance(methods.make_planner("toy"), RoundRobin)
    assert method_info("toy") is toy and "toy" not in methods.METHODS


def test_a_registered_method_runs_in_a_suite(toy: Method, tmp_path) -> None:
    spec = RunSpec(method="toy", city="nyc", scenario="P8_C3_T600", scenario_seed=2)
    out = execute_run(spec.to_dict(), str(tmp_path), {})
    assert out["status"] == "ok", out["error"]
    assert (out["label"], out["category"]) == ("Toy round robin", "Toys")
    assert out["metrics"]["n_served"] == 8


def test_names_are_read_from_the_registry() -> None:
    assert dict(DISPATCHERS) == {n: REGISTRY[n].description for n in ("two-level", "greedy")}
    assert tuple(MANUAL_OBJECTIVES) == methods.MANUAL_OBJECTIVE_NAMES  # built from one table
    assert set(methods.METHODS) <= set(REGISTRY)
    with pytest.raises(ValueError, match="already registered"):
        register(Method("greedy"))


def test_every_factory_resolves() -> None:
    for m in REGISTRY.values():
        for ref in (m.factory, m.searcher, m.simulation, m.experiment):
            if isinstance(ref, str):
                module, _, attr = ref.partition(":")
                __import__(module)
                assert callable(getattr(sys.modules[module], attr)), ref
        if m.base is not None:
            assert m.base in REGISTRY


WHY = (
    "method 'rl-seq' needs PyTorch (the `rl` extra), which is not installed: "
    "pip install 'modevolve[rl]'"
)


def test_a_missing_extra_says_why_and_how(monkeypatch, tmp_path) -> None:
    monkeypatch.setitem(sys.modules, "torch", None)  # `import torch` fails
    sc = make_scenario("nyc", 5, 3, 300, seed=1)
    with pytest.raises(MethodUnavailable) as e:
        methods.run_method(sc, "rl-seq")
    assert str(e.value) == WHY
    spec = RunSpec(method="rl-seq", city="nyc", scenario="P5_C3_T300", scenario_seed=1)
    out = execute_run(spec.to_dict(), str(tmp_path), {})
    assert out["status"] == "missing"
    assert out["error"] == WHY


def test_unknown_and_non_planner_methods() -> None:
    with pytest.raises(MethodUnavailable, match="unknown method 'nope'"):
        methods.make_planner("nope")
    with pytest.raises(MethodUnavailable, match="run by the experiments"):
        methods.make_planner("ours")


def test_a_variant_is_its_base_with_its_options() -> None:
    sc = make_scenario("chicago", 12, 4, 600, seed=3)
    variant = methods.run_method(sc, "distance-utilization")
    base = methods.run_method(sc, "two-level", objective="distance-utilization")
    assert variant.total_wait_s == base.total_wait_s
    assert REGISTRY["distance-utilization"].row()["variant_of"] == "two-level"
    assert REGISTRY["rl-seq"].row()["needs"] == "pip install 'modevolve[rl]'"
