"""The public surface a notebook user sees: `import modevolve`."""

from __future__ import annotations

import sys

import modevolve as mv


def test_public_names_exist() -> None:
    for name in mv.__all__:
        assert hasattr(mv, name), name


def test_library_round_trip(tmp_path) -> None:
    sc = mv.make_scenario("chicago", 20, 8, 600, seed=5)
    res = mv.simulate(sc, mv.TwoLevelDispatcher(mv.manual_objective("first-job-wait")))
    assert mv.check_invariants(res) == []
    assert mv.run_method(sc, "greedy").metrics["n_served"] == 20
    out = mv.evolve(
        sc, mv.OfflineProposer(0), mv.EvolveSettings(population=1, iterations=1), tmp_path / "r"
    )
    assert out.summary["evaluations"] == 2


def test_evolve_is_the_package_and_the_function() -> None:
    import modevolve.evolve.run as r
    from modevolve.evolve import evolve, run

    assert run is r and evolve is r.evolve
    assert mv.evolve is sys.modules["modevolve.evolve"] and callable(mv.evolve)


def test_calling_the_package_calls_the_function(monkeypatch) -> None:
    import modevolve.evolve as package

    seen = []
    monkeypatch.setattr(package, "evolve", lambda *a, **k: seen.append((a, k)) or "result")
    assert mv.evolve(1, 2, run_dir="x") == "result"
    assert seen == [((1, 2), {"run_dir": "x"})]
