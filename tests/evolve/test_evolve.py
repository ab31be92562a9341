"""The full method end to end on a small scenario, with resume and broken answers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from modevolve.dispatch.objectives import manual_objective
from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.evolve import EvolveSettings, LocalExecutor, evolve, replay_best
from modevolve.proposers import OfflineProposer, RecordedProposer
from modevolve.scenarios import make_scenario
from modevolve.sim import simulate


@pytest.fixture(scope="module")
def small():
    return make_scenario("nyc", 24, 12, 600, seed=4)


SETTINGS = EvolveSettings(population=3, iterations=2, seed=1)


def test_offline_evolution_beats_default_and_replays(tmp_path: Path, small) -> None:
    res = evolve(
        small, OfflineProposer(1), SETTINGS, tmp_path / "run", executor=LocalExecutor("serial")
    )
    s = res.summary
    assert s["evaluations"] == 9
    assert s["best_mean_wait_min"] <= s["default_mean_wait_min"]
    assert s["llm_calls"] == 0 and s["error_rate"] == 0.0
    assert replay_best(tmp_path / "run", small, SETTINGS) == res.best.fitness
    for f in ("config.json", "summary.json", "convergence.csv", "best/objective.txt"):
        assert (tmp_path / "run" / f).exists()
    assert len(list((tmp_path / "run" / "individuals").glob("ind_*.json"))) == 9
    gen = json.loads((tmp_path / "run" / "generations" / "gen_002.json").read_text())
    assert gen["best_fitness"] == res.best.fitness


class Killed(Exception):
    pass


@pytest.mark.parametrize("kill_after", [2, 5])
def test_resume_after_kill_matches_uninterrupted(tmp_path: Path, small, kill_after: int) -> None:
    full = evolve(
        small, OfflineProposer(1), SETTINGS, tmp_path / "full", executor=LocalExecutor("serial")
    )
    seen = []

    def killer(event):
        if event["kind"] == "individual":
            seen.append(event["individual"].id)
            if len(seen) == kill_after:
                raise Killed

    with pytest.raises(Killed):
        evolve(
            small,
            OfflineProposer(1),
            SETTINGS,
            tmp_path / "part",
            executor=LocalExecutor("serial"),
            on_event=killer,
        )
    counted = []

    def count(event):
        if event["kind"] == "individual":
            counted.append(event["individual"].id)

    resumed = evolve(
        small,
        OfflineProposer(1),
        SETTINGS,
        tmp_path / "part",
        resume=True,
        executor=LocalExecutor("serial"),
        on_event=count,
    )
    assert len(counted) == 9 - kill_after  # finished individuals are not evaluated again
    assert [(p.id, p.fitness) for p in resumed.population] == [
        (p.id, p.fitness) for p in full.population
    ]


def test_every_answer_invalid_runs_on_fallback(tmp_path: Path, small) -> None:
    answers = tmp_path / "answers.jsonl"
    answers.write_text(
        "\n".join(json.dumps({"text": t}) for t in ["import os", "no code here", "def f(: pass"])
        + "\n"
    )
    settings = EvolveSettings(population=2, iterations=1, seed=0)
    res = evolve(
        small,
        RecordedProposer(answers, cycle=True),
        settings,
        tmp_path / "bad",
        executor=LocalExecutor("serial"),
    )
    s = res.summary
    assert s["error_rate"] == 1.0 and s["failed_runs"] == 0
    default = simulate(small, TwoLevelDispatcher(manual_objective("default")))
    assert s["best_mean_wait_min"] == pytest.approx(default.mean_wait_min)
    assert set(s["errors_by_kind"]) <= {"extraction", "syntax", "forbidden"}


def test_existing_run_dir_needs_resume(tmp_path: Path, small) -> None:
    from modevolve.errors import ModevolveError

    settings = EvolveSettings(population=1, iterations=0)
    evolve(small, OfflineProposer(0), settings, tmp_path / "r", executor=LocalExecutor("serial"))
    with pytest.raises(ModevolveError, match="--resume"):
        evolve(
            small, OfflineProposer(0), settings, tmp_path / "r", executor=LocalExecutor("serial")
        )


def test_process_pool_gives_the_same_result(tmp_path: Path, small) -> None:
    settings = EvolveSettings(population=2, iterations=1, seed=2)
    a = evolve(
        small, OfflineProposer(2), settings, tmp_path / "a", executor=LocalExecutor("serial")
    )
    b = evolve(
        small, OfflineProposer(2), settings, tmp_path / "b", executor=LocalExecutor("process", 2)
    )
    assert [(p.id, p.fitness) for p in a.population] == [(p.id, p.fitness) for p in b.population]
