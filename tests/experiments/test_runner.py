"""The runner: statuses per run, skip-if-done, resume after a kill, identical executors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from modevolve.dispatch.two_level import TwoLevelDispatcher
from modevolve.evolve.executor import LocalExecutor
from modevolve.experiments import runner
from modevolve.experiments.runner import load_result, run_suite
from modevolve.experiments.suites import unique_runs

from ._tiny import TINY, TRAIN, metrics_by_run


def test_statuses_files_and_skip(tiny_bench: Path, tmp_path: Path) -> None:
    specs = unique_runs(TINY.runs())
    res = {s.run_id: load_result(tiny_bench, s.run_id) for s in specs}
    assert all(r is not None for r in res.values())
    by_method = {}
    for s in specs:
        by_method.setdefault(s.method, set()).add(res[s.run_id]["status"])
    assert by_method["no-such-method"] == {"missing"}
    assert all(
        by_method[m] == {"ok"} for m in ("default", "greedy", "distance", "ours", "transfer")
    )
    miss = next(r for r in res.values() if r["status"] == "missing")
    assert "no-such-method" in miss["error"] and "not one of" in miss["error"]
    ours = res[TRAIN.run_id]
    assert ours["search"]["replay_matches"] is True
    assert ours["search"]["evaluations"] == 4
    assert (tiny_bench / ours["evolve_dir"] / "best" / "steps").is_dir()
    assert (tiny_bench / "suites" / "tiny.json").is_file()
    tr = next(r for r in res.values() if r["method"] == "transfer" and "P14" in r["run_id"])
    assert tr["transfer"]["source"] == TRAIN.run_id
    assert tr["transfer"]["steps_reusing_last_file"] >= 1
    for r in res.values():
        if r["status"] == "ok":
            assert (tiny_bench / r["files"]["records"]).is_file()
            assert "wall_s" not in r["metrics"] and "wall_s" in r["timing"]
    # a second pass does nothing but retry the missing method
    out = tmp_path / "copy"
    shutil.copytree(tiny_bench, out)
    again = run_suite(TINY, out, LocalExecutor("serial"), progress=False)
    assert {s.split("_")[0] for s in again.executed} == {"no-such-method"}
    assert len(again.skipped) == len(specs) - 2


class Killed(Exception):
    pass


@pytest.mark.parametrize("kill_after", [1, 6])
def test_resume_after_kill_equals_uninterrupted(
    tiny_bench: Path, tmp_path: Path, kill_after: int
) -> None:
    seen = []

    def killer(spec, result):
        seen.append(spec.run_id)
        if len(seen) == kill_after:
            raise Killed

    part = tmp_path / "part"
    with pytest.raises(Killed):
        run_suite(TINY, part, LocalExecutor("serial"), progress=False, on_result=killer)
    assert len(list((part / "runs").glob("*.json"))) == kill_after
    resumed = run_suite(TINY, part, LocalExecutor("serial"), progress=False)
    assert len(resumed.skipped) == kill_after - sum(
        1 for r in seen if r.startswith("no-such-method")
    )
    assert metrics_by_run(part) == metrics_by_run(tiny_bench)


def test_evolution_resumes_in_its_run_dir(tiny_bench: Path, tmp_path: Path) -> None:
    """Killed inside an evolution: the run dir keeps finished individuals and is resumed."""
    out = tmp_path / "b"
    only = TRAIN.run_id
    shutil.copytree(tiny_bench / "evolve" / only, out / "evolve" / only)
    # drop the summary and one individual, as a kill in mid-search would
    (out / "evolve" / only / "summary.json").unlink()
    next((out / "evolve" / only / "individuals").glob("ind_*.json")).unlink()
    run_suite(TINY, out, LocalExecutor("serial"), progress=False, only=lambda s: s.run_id == only)
    a = json.loads((out / "runs" / f"{only}.json").read_text())
    b = json.loads((tiny_bench / "runs" / f"{only}.json").read_text())
    assert a["metrics"] == b["metrics"] and a["search"] == b["search"]


def test_process_executor_gives_identical_results(tiny_bench: Path, tmp_path: Path) -> None:
    out = tmp_path / "proc"
    ex = LocalExecutor("process", 2)
    try:
        run_suite(TINY, out, ex, progress=False)
    finally:
        ex.close()
    assert metrics_by_run(out) == metrics_by_run(tiny_bench)


def test_errors_are_recorded_and_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(info, *args):
        if info.name == "greedy":
            raise RuntimeError("solver exploded")
        return real(info, *args)

    real = runner.run_planner_method
    monkeypatch.setattr(runner, "run_planner_method", boom)
    only = lambda s: s.method in ("greedy", "default") and s.scenario_seed == 1  # noqa: E731
    first = run_suite(TINY, tmp_path, LocalExecutor("serial"), progress=False, only=only)
    assert sorted(first.status.values()) == ["error", "ok"]
    err = next(load_result(tmp_path, k) for k, v in first.status.items() if v == "error")
    assert err["error"] == "RuntimeError: solver exploded" and "traceback" in err
    again = run_suite(TINY, tmp_path, LocalExecutor("serial"), progress=False, only=only)
    assert again.executed == []
    monkeypatch.setattr(runner, "run_planner_method", real)
    retry = run_suite(
        TINY, tmp_path, LocalExecutor("serial"), progress=False, only=only, retry_failed=True
    )
    assert len(retry.executed) == 1 and retry.count("ok") == 2


def test_unreadable_result_is_run_again(tiny_bench: Path, tmp_path: Path) -> None:
    out = tmp_path / "c"
    shutil.copytree(tiny_bench, out)
    victim = next(s for s in TINY.runs() if s.method == "default")
    (out / "runs" / f"{victim.run_id}.json").write_text("{not json")
    again = run_suite(TINY, out, LocalExecutor("serial"), progress=False)
    assert victim.run_id in again.executed
    assert metrics_by_run(out) == metrics_by_run(tiny_bench)


@pytest.mark.parametrize(
    ("preset", "mode"), [("best", "rounds"), ("paper", "batch"), (None, "batch")]
)
def test_a_transfer_replays_its_source_in_the_sources_level1_mode(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, preset: str | None, mode: str
) -> None:
    """A transfer uses the preset in its source's `best/steps/replay.json` (a `--preset best`
    source replayed in batch level 1 would be silently different); none: the paper's."""
    from modevolve.dispatch.replay_manifest import read_manifest as real_read

    src = tmp_path / "src"
    steps = src / "best" / "steps"
    steps.mkdir(parents=True)
    corpus = Path(__file__).parents[1] / "data" / "level1_corpus" / "01_default_blueprint.txt"
    shutil.copy(corpus, steps / "step_000.txt")
    seen: dict[str, object] = {}

    def fake_manifest(folder: Path) -> object:
        assert Path(folder) == steps and real_read(folder) is None
        return None if preset is None else type("M", (), {"level1_mode": mode})()

    def fake_simulate(scenario: object, planner: TwoLevelDispatcher, semantics: str) -> object:
        seen["mode"] = planner.level1_mode
        raise StopIteration

    monkeypatch.setattr(
        runner, "load_result", lambda out, rid: {"status": "ok", "evolve_dir": "src"}
    )
    monkeypatch.setattr(runner, "read_manifest", fake_manifest)
    monkeypatch.setattr(runner, "simulate", fake_simulate)
    spec = next(s for s in TINY.runs() if s.method == "transfer")
    with pytest.raises(StopIteration):
        runner.transfer(spec, None, tmp_path, runner.RunOptions())  # type: ignore[arg-type]
    assert seen["mode"] == mode
