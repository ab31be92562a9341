"""The public surface a notebook user sees: `import modevolve`."""

from __future__ import annotations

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
